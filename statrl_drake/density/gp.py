"""Gaussian-process regression as a conditional density estimator, book §10.1.1.

The regression-based model of §10.1.1, ``y = f(x) + eps`` with Gaussian noise, read in the
Bayesian way the section points to (Rasmussen & Williams 2006, ch. 2 and 5): a zero-mean GP
prior with a Gaussian kernel on ``f``, one independent GP per output coordinate, and the
hyper-parameters (kernel width, signal and noise variances) chosen by maximising the log
evidence with analytic gradients (R&W eq. 5.8-5.9). The estimate is Gaussian,
``p-hat(y|x) = prod_j N(y_j; m_j(x), v_j(x))`` with the GP predictive mean and variance
(noise included). Written with numpy/scipy only: scikit-learn is not a dependency.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_solve, cholesky, solve_triangular
from scipy.optimize import minimize

from statrl_drake.density.base import DensityMixin
from statrl_drake.density.kernels import sq_dist
from statrl_drake.density.registry import register
from statrl_drake.density.validation import (
    STANDARDISATION,
    check_fitted,
    check_x,
    check_xy,
    standardiser,
)
from statrl_drake.io import Fitted, Saveable
from statrl_drake.rollout import check_count

__all__ = ["GaussianProcessModel"]

_LOG_2PI = np.log(2.0 * np.pi)
# log-parameter bounds (standardised units): length scale, signal variance, noise variance
_BOUNDS = [(np.log(1e-2), np.log(1e3)), (np.log(1e-4), np.log(1e3)), (np.log(1e-6), 1.0)]


@register("gp")
class GaussianProcessModel(DensityMixin, Saveable):
    """GP-regression transition model with evidence-maximised hyper-parameters (§10.1.1).

    Inputs and outputs are standardised per coordinate. For output ``j`` the kernel is
    ``k(x, x') = s_j^2 exp(-||x - x'||^2 / (2 l_j^2)) + r_j^2 [x = x']``.

    Parameters
    ----------
    length_scale, signal_variance, noise_variance : float
        Hyper-parameters (standardised units); the starting point of the evidence
        maximisation when ``optimize`` is true, used as given otherwise.
    optimize : bool
        Maximise the log marginal likelihood (type-II maximum likelihood) with L-BFGS-B.
    max_evidence_samples : int
        The evidence is maximised on a random subsample of at most this many training pairs
        (its cost is cubic); the posterior then uses all of them.
    max_train_samples : int, optional
        The posterior is conditioned on a random subset of at most this many training pairs
        (the subset-of-data approximation, Rasmussen & Williams 2006 §8.3.3); ``None``: on
        all of them. Prediction costs ``O(m^2)`` per query and output for ``m`` pairs, which
        decides the cost of artificial rollouts (2,000 trajectories x 100 steps per M-PGPE
        update, §10.3.2); the evidence subsample is drawn inside this subset.
    max_iter : int
        Iteration cap of the optimiser, per output coordinate.
    random_state : int or numpy.random.Generator, optional
        Seeds the evidence subsample.

    Attributes
    ----------
    length_scale_, signal_variance_, noise_variance_ : ndarray (dy,)
    log_evidence_ : ndarray (dy,)
        Log marginal likelihood of the (sub)sample at the chosen hyper-parameters.
    x_train_ : ndarray (n, dx)
        Standardised training inputs.
    x_mean_, x_scale_, y_mean_, y_scale_ : ndarray

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, size=(50, 1))
    >>> Y = 2 * X + 0.1 * rng.normal(size=(50, 1))
    >>> mean, var = GaussianProcessModel(random_state=0).fit(X, Y).predict([[0.5]])
    >>> bool(abs(mean[0, 0] - 1.0) < 0.1), bool(var[0, 0] < 0.05)
    (True, True)
    """

    def __init__(
        self,
        length_scale: float = 1.0,
        signal_variance: float = 1.0,
        noise_variance: float = 0.1,
        optimize: bool = True,
        max_evidence_samples: int = 1000,
        max_iter: int = 100,
        random_state=None,
        max_train_samples: int | None = None,
    ) -> None:
        self.length_scale = length_scale
        self.signal_variance = signal_variance
        self.noise_variance = noise_variance
        self.optimize = optimize
        self.max_evidence_samples = max_evidence_samples
        self.max_iter = max_iter
        self.random_state = random_state
        self.max_train_samples = max_train_samples

    def fit(self, X, Y) -> GaussianProcessModel:
        """Choose hyper-parameters per output, then factor the full kernel matrices.

        Parameters
        ----------
        X : array_like (n, dx)
        Y : array_like (n, dy)

        Returns
        -------
        self : GaussianProcessModel
        """
        X, Y = check_xy(X, Y)
        for name in ("length_scale", "signal_variance", "noise_variance"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        rng = np.random.default_rng(self.random_state)
        m = self.max_train_samples
        if m is not None:
            m = check_count("max_train_samples", m)
            if X.shape[0] > m:
                keep = np.sort(rng.choice(X.shape[0], size=int(m), replace=False))
                X, Y = X[keep], Y[keep]
        self.x_mean_, self.x_scale_ = standardiser(X)
        self.y_mean_, self.y_scale_ = standardiser(Y)
        xs = (X - self.x_mean_) / self.x_scale_
        ys = (Y - self.y_mean_) / self.y_scale_
        n, dy = ys.shape
        sub = np.arange(n)
        if n > self.max_evidence_samples:
            sub = np.sort(rng.choice(n, size=int(self.max_evidence_samples), replace=False))
        d2_sub = sq_dist(xs[sub], xs[sub])
        theta0 = np.log([self.length_scale, self.signal_variance, self.noise_variance])
        thetas, evid = np.empty((dy, 3)), np.empty(dy)
        for j in range(dy):  # independent GP per output coordinate
            theta = np.clip(theta0, *np.array(_BOUNDS).T)
            if self.optimize:
                res = minimize(
                    _neg_log_evidence,
                    theta,
                    args=(d2_sub, ys[sub, j]),
                    jac=True,
                    method="L-BFGS-B",
                    bounds=_BOUNDS,
                    options={"maxiter": int(self.max_iter)},
                )
                theta = res.x
            thetas[j] = theta
            evid[j] = -_neg_log_evidence(theta, d2_sub, ys[sub, j])[0]
        self.length_scale_, self.signal_variance_, self.noise_variance_ = np.exp(thetas).T
        self.log_evidence_ = evid
        d2 = sq_dist(xs, xs)
        self._chol_, self._chol_inv_ = [], np.empty((dy, n, n))
        self._weights_ = np.empty((n, dy))
        eye = np.eye(n)
        for j in range(dy):
            chol = cholesky(_kernel(thetas[j], d2, noise=True), lower=True)
            self._chol_.append(chol)
            self._chol_inv_[j] = solve_triangular(chol, eye, lower=True)
            self._weights_[:, j] = cho_solve((chol, True), ys[:, j])
        self.x_train_ = xs
        return self

    FITTED = {
        "x_train_": Fitted("array", ("n", "dx")),
        "_weights_": Fitted("array", ("n", "dy")),
        **STANDARDISATION,
        "length_scale_": Fitted("array", ("dy",), positive=True),
        "signal_variance_": Fitted("array", ("dy",), positive=True),
        "noise_variance_": Fitted("array", ("dy",), positive=True),
        "log_evidence_": Fitted("array", ("dy",), finite=False),
        "_chol_inv_": Fitted("array", ("dy", "n", "n")),
    }
    """The fitted state saved and loaded (:class:`~statrl_drake.io.Saveable`): what
    prediction needs, the training inputs, the weights ``K^-1 y`` and the inverse Cholesky
    factors (the factors themselves, used only while fitting, are not saved)."""

    def predict(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Predictive mean and variance (noise included) in original units, each ``(n, dy)``."""
        check_fitted(self, "x_train_")
        X = check_x(X, self.x_train_.shape[1])
        d2 = sq_dist((X - self.x_mean_) / self.x_scale_, self.x_train_)
        dy = self._weights_.shape[1]
        mean = np.empty((X.shape[0], dy))
        var = np.empty((X.shape[0], dy))
        for j in range(dy):
            theta = np.log(
                [self.length_scale_[j], self.signal_variance_[j], self.noise_variance_[j]]
            )
            k = _kernel(theta, d2, noise=False)
            mean[:, j] = k @ self._weights_[:, j]
            # L^-1 k^T as one matrix product with the stored inverse factor (a triangular
            # solve per call costs the same flops but runs several times slower).
            v = self._chol_inv_[j] @ k.T
            var_f = np.maximum(self.signal_variance_[j] - (v**2).sum(axis=0), 0.0)
            var[:, j] = var_f + self.noise_variance_[j]
        return self.y_mean_ + self.y_scale_ * mean, var * self.y_scale_**2

    def _mean_var_y(self, X, Y):
        mean, var = self.predict(X)
        Y = check_x(Y, mean.shape[1], name="Y")
        if Y.shape[0] != mean.shape[0]:
            raise ValueError(f"Y has {Y.shape[0]} rows, expected {mean.shape[0]} to match X")
        return mean, var, Y

    def log_density(self, X, Y) -> np.ndarray:
        """``log p-hat(y_i|x_i) = sum_j log N(y_ij; m_j(x_i), v_j(x_i))``, shape ``(n,)``."""
        mean, var, Y = self._mean_var_y(X, Y)
        return -0.5 * (_LOG_2PI + np.log(var) + (Y - mean) ** 2 / var).sum(axis=1)

    def score_samples(self, X, Y) -> np.ndarray:
        """Alias of :meth:`log_density`."""
        return self.log_density(X, Y)

    def cde_error(self, X, Y) -> float:
        """Table 11.1's held-out error ``1/2 mean ∫p-hat^2 dy - mean p-hat(y_i|x_i)``.

        For a Gaussian, ``∫ p-hat(y|x)^2 dy = prod_j (4 pi v_j(x))^(-1/2)``. Lower is better
        (what :meth:`score` used to return).
        """
        mean, var, Y = self._mean_var_y(X, Y)
        sq_int = np.exp(-0.5 * np.log(4.0 * np.pi * var).sum(axis=1))
        dens = np.exp(-0.5 * (_LOG_2PI + np.log(var) + (Y - mean) ** 2 / var).sum(axis=1))
        return float(0.5 * sq_int.mean() - dens.mean())

    def sample(self, X, rng=None) -> np.ndarray:
        """Draw ``y ~ N(m(x), diag v(x))`` for each row of ``X``; shape ``(n, dy)``."""
        rng = np.random.default_rng(rng)
        mean, var = self.predict(X)
        return mean + np.sqrt(var) * rng.standard_normal(mean.shape)


def _kernel(theta: np.ndarray, d2: np.ndarray, noise: bool) -> np.ndarray:
    ell, s2, r2 = np.exp(theta)
    k = s2 * np.exp(-d2 / (2.0 * ell**2))
    if noise:
        k[np.diag_indices_from(k)] += r2
    return k


def _neg_log_evidence(theta: np.ndarray, d2: np.ndarray, y: np.ndarray):
    """Negative log marginal likelihood and its gradient in log-parameters (R&W eq. 5.9)."""
    ell, _, r2 = np.exp(theta)
    kf = _kernel(theta, d2, noise=False)
    k = kf.copy()
    k[np.diag_indices_from(k)] += r2
    try:
        chol = cholesky(k, lower=True)
    except np.linalg.LinAlgError:
        return np.inf, np.zeros(3)
    a = cho_solve((chol, True), y)
    nll = 0.5 * y @ a + np.log(np.diag(chol)).sum() + 0.5 * len(y) * _LOG_2PI
    w = np.outer(a, a) - cho_solve((chol, True), np.eye(len(y)))
    grad = -0.5 * np.array(
        [
            np.sum(w * kf * d2) / ell**2,  # d K / d log l
            np.sum(w * kf),  # d K / d log s^2
            r2 * np.trace(w),  # d K / d log r^2
        ]
    )
    return nll, grad
