"""A standard conditional KDE to compare against: statsmodels' ``KDEMultivariateConditional``.

Not a method of the book: an outside reference for Tables 11.1 / 11.2, from a well-kept
library (``pip install statrl_drake[peers]``). statsmodels chooses one bandwidth per input
and output coordinate by likelihood cross-validation (``bw="cv_ml"``, leave-one-out,
Nelder-Mead over all bandwidths); the estimate is then the Nadaraya-Watson-weighted
Gaussian product-kernel mixture

    p-hat(y | x) = sum_i w_i(x) N(y; y_i, diag(h_y^2)),
    w_i(x) ∝ prod_k exp(-(x_k - x_ik)^2 / (2 h_xk^2)),

which is what statsmodels' ``pdf`` evaluates. We evaluate it ourselves from the chosen
bandwidths (in log space, so far queries keep finite weights; a test checks it against
statsmodels' ``pdf``) because Table 11.1's criterion needs ``∫ p-hat(y|x)^2 dy``, which
for this mixture is closed form.

The scaled distances ``sum_k ((x_k - x_ik) / h_k)^2`` are computed from the differences,
as statsmodels does, not as ``|u|^2 + |c|^2 - 2 u.c``: likelihood cross-validation puts the
bandwidth of a discrete or near-constant input at statsmodels' floor of ``1e-10``, where
``u = x / h`` is about ``1e10`` and the expanded form's rounding error (``~1e4``) swamps
the distance between tied values (0), so the weights would be wrong.

Cost of ``cv_ml``: each likelihood evaluation is ``O(n^2 (d_x + d_y))`` and Nelder-Mead
takes hundreds of them per bandwidth vector, so it grows quickly with ``n`` and the
dimension (measured timings are in :mod:`statrl_drake.experiments.table11_1`'s docstring).
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.special import logsumexp

from statrl_drake.density.base import DensityMixin
from statrl_drake.density.kernels import log_mixture_weights, sample_categorical
from statrl_drake.density.registry import register
from statrl_drake.density.validation import check_fitted, check_x, check_xy, standardiser

__all__ = ["StatsmodelsConditionalKDE"]

_LOG_2PI = np.log(2.0 * np.pi)


@register("statsmodels_kde")
class StatsmodelsConditionalKDE(DensityMixin):
    """statsmodels' conditional KDE with per-coordinate bandwidths (outside reference).

    Parameters
    ----------
    bw : str or array_like
        statsmodels' bandwidth rule for all coordinates: ``"cv_ml"`` (likelihood
        cross-validation, default), ``"cv_ls"``, ``"normal_reference"``, or explicit
        bandwidths ``(d_y + d_x,)`` (outputs first, standardised units).

    Attributes
    ----------
    bw_y_, bw_x_ : ndarray
        The bandwidths of the output and input coordinates (standardised units).
    x_train_, y_train_ : ndarray
        Standardised training samples.
    x_mean_, x_scale_, y_mean_, y_scale_ : ndarray
    fit_seconds_ : float
        Wall time of statsmodels' bandwidth selection.
    """

    def __init__(self, bw="cv_ml") -> None:
        self.bw = bw

    def fit(self, X, Y) -> StatsmodelsConditionalKDE:
        """Standardise, let statsmodels choose the bandwidths, keep the samples."""
        X, Y = check_xy(X, Y)
        try:
            from statsmodels.nonparametric.kernel_density import KDEMultivariateConditional
        except ImportError as err:
            raise ImportError(
                "StatsmodelsConditionalKDE needs statsmodels: "
                "`pip install statrl_drake[peers]` (or `pip install statsmodels`)"
            ) from err
        self.x_mean_, self.x_scale_ = standardiser(X)
        self.y_mean_, self.y_scale_ = standardiser(Y)
        xs = (X - self.x_mean_) / self.x_scale_
        ys = (Y - self.y_mean_) / self.y_scale_
        dx, dy = xs.shape[1], ys.shape[1]
        bw = self.bw if isinstance(self.bw, str) else np.asarray(self.bw, dtype=float)
        if not isinstance(bw, str) and (bw.shape != (dx + dy,) or not np.all(bw > 0)):
            raise ValueError(f"bw must be a rule name or {dx + dy} positive bandwidths, got {bw}")
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            # statsmodels' bandwidth search calls a pandas helper that warns about a
            # future default of its own random generator; the search does not use it
            warnings.filterwarnings(
                "ignore", message=".*entropy initialized", category=FutureWarning
            )
            model = KDEMultivariateConditional(
                endog=[ys[:, j] for j in range(dy)],
                exog=[xs[:, k] for k in range(dx)],
                dep_type="c" * dy,
                indep_type="c" * dx,
                bw=bw,
            )
        self.fit_seconds_ = time.perf_counter() - t0
        chosen = np.asarray(model.bw, dtype=float)
        if not np.all(np.isfinite(chosen) & (chosen > 0)):
            raise RuntimeError(f"statsmodels chose non-positive bandwidths {chosen}")
        self.bw_y_, self.bw_x_ = chosen[:dy].copy(), chosen[dy:].copy()
        self.x_train_, self.y_train_ = xs, ys
        return self

    def _log_weights(self, X) -> np.ndarray:
        check_fitted(self, "x_train_")
        X = check_x(X, self.x_train_.shape[1])
        xs = (X - self.x_mean_) / self.x_scale_
        d2 = scaled_sq_dist(xs, self.x_train_, self.bw_x_, relative=True)
        return log_mixture_weights(-0.5 * d2, np.zeros(len(self.x_train_)))

    def _scaled_y(self, Y, n: int) -> np.ndarray:
        Y = check_x(Y, self.y_train_.shape[1], name="Y")
        if Y.shape[0] != n:
            raise ValueError(f"Y has {Y.shape[0]} rows, expected {n} to match X")
        return (Y - self.y_mean_) / self.y_scale_

    def _log_kernel_y(self, ys: np.ndarray) -> np.ndarray:
        """``log N(ys_i; y_l, diag(h_y^2))`` in standardised units, ``(n, n_train)``."""
        d2 = scaled_sq_dist(ys, self.y_train_, self.bw_y_)
        dy = self.y_train_.shape[1]
        return -0.5 * d2 - (0.5 * dy * _LOG_2PI + np.sum(np.log(self.bw_y_)))

    def log_density(self, X, Y) -> np.ndarray:
        """``log p-hat(y_i | x_i)`` in the original units of ``Y``, shape ``(n,)``."""
        log_w = self._log_weights(X)
        ys = self._scaled_y(Y, log_w.shape[0])
        log_p = logsumexp(log_w + self._log_kernel_y(ys), axis=1)
        return log_p - np.sum(np.log(self.y_scale_))

    def score_samples(self, X, Y) -> np.ndarray:
        """Alias of :meth:`log_density`."""
        return self.log_density(X, Y)

    def cde_error(self, X, Y) -> float:
        """Table 11.1's held-out error ``1/2 mean ∫p-hat^2 dy - mean p-hat(y_i|x_i)``.

        Closed form, original units, lower is better (see :meth:`LSCDE.cde_error`; what
        :meth:`score` used to return). For the Gaussian mixture,
        ``∫ p-hat(y|x)^2 dy = w^T G w`` with ``G_ll' = N(y_l; y_l', diag(2 h_y^2))``.
        """
        log_w = self._log_weights(X)
        ys = self._scaled_y(Y, log_w.shape[0])
        # G is evaluated at bandwidth sqrt(2) h_y: distances at h_y, halved
        d2 = scaled_sq_dist(self.y_train_, self.y_train_, self.bw_y_)
        dy = self.y_train_.shape[1]
        log_g = -0.25 * d2 - (0.5 * dy * np.log(4.0 * np.pi) + np.sum(np.log(self.bw_y_)))
        w = np.exp(log_w)
        sq_int = np.einsum("il,il->i", w @ np.exp(log_g), w)
        dens = np.exp(logsumexp(log_w + self._log_kernel_y(ys), axis=1))
        return float((0.5 * sq_int.mean() - dens.mean()) / np.prod(self.y_scale_))

    def sample(self, X, rng=None) -> np.ndarray:
        """Draw a training sample by its weight, then ``y = y_i + h_y eps``; ``(n, d_y)``."""
        rng = np.random.default_rng(rng)
        log_w = self._log_weights(X)
        y = self.y_train_[sample_categorical(log_w, rng)]
        ys = y + self.bw_y_ * rng.standard_normal(y.shape)
        return self.y_mean_ + self.y_scale_ * ys


def scaled_sq_dist(A, B, scale, relative: bool = False, max_elements: int = 2**22) -> np.ndarray:
    """``sum_k ((a_ik - b_jk) / scale_k)^2`` from the differences, shape ``(n, m)``.

    Exact where the expanded ``|a/s|^2 + |b/s|^2 - 2 (a/s).(b/s)`` is not: with a tiny
    ``scale_k`` both squared norms are huge and their rounding error swamps the distance
    between equal or close coordinates. Rows of ``A`` are taken in blocks so that the
    ``(rows, m, d)`` difference tensor holds at most about ``max_elements`` numbers.

    With ``relative=True`` each coordinate's term has its minimum over ``B`` subtracted
    (per row of ``A``) before the sum: the result differs from the distances by a constant
    per row, which cancels in row-normalised kernel weights, and a coordinate on which all
    of ``B`` agree (a constant input) contributes exactly 0 instead of a term so large
    (``1e30`` for a query off a column scaled by ``1e-15``) that it absorbs the others.
    """
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    scale = np.asarray(scale, dtype=float)
    n, m, d = A.shape[0], B.shape[0], A.shape[1]
    out = np.empty((n, m))
    rows = max(1, max_elements // max(1, m * d))
    for start in range(0, n, rows):
        diff = A[start : start + rows, None, :] - B[None, :, :]
        diff /= scale
        np.square(diff, out=diff)
        if relative:
            diff -= diff.min(axis=1, keepdims=True)
        np.sum(diff, axis=2, out=out[start : start + rows])
    return out
