"""Sufficient dimension reduction by SCE (book §11.2) and SMI (§11.2.3) on the Grassmann manifold.

Both reducers look for ``W`` (``d_z x d_x``, ``W W^T = I``) such that ``y`` and ``x`` are
conditionally independent given ``z = W x`` (Eq. 11.1), by natural-gradient ascent of a
least-squares criterion ``S(W)`` (:mod:`statrl_drake.reduction.criteria`) along geodesics
(:mod:`statrl_drake.reduction.grassmann`).

Choices the book leaves open, following Tangkaratt, Xie & Sugiyama (2015) and Suzuki &
Sugiyama (2013) where they say more, and ours otherwise:

- Inputs and outputs are standardised once per coordinate (zero mean, unit variance) and
  ``W`` acts on standardised inputs; ``z`` itself is *not* re-standardised, so that
  ``S(W)`` is a smooth function of ``W`` alone (re-standardising ``z`` would make every
  gradient depend on ``W`` through the scales as well). One width ``sigma`` serves the
  ``z`` and the ``y`` kernels, as in :class:`statrl_drake.density.LSCDE`.
- ``B`` kernel centres are subsampled once and shared by every restart, fold and
  candidate dimension; the centres move with ``W`` (``z_b = W x_b``) and the gradient
  accounts for it.
- ``(sigma, lam)`` are chosen by K-fold cross-validation at the start, every ``cv_every``
  accepted updates (§11.2.2: "once every several gradient updates") and whenever the
  ascent stalls under the current pair; the run ends when a freshly cross-validated pair
  cannot improve ``S`` by a relative ``tol`` (or after ``max_iter`` updates). The width
  grid is ``sigma_factors`` times the median distance of the joint centre vectors
  ``(z_b, y_b)``.
- ``(sigma, lam)`` are scored by the held-out loss ``cv_loss`` of the normalised LSCDE fit
  on ``z`` (SCE) or by the held-out LSMI criterion (SMI). The default ``"kl"`` (held-out
  negative log-likelihood, the default of the LSCDE authors' MATLAB code) rather than the
  squared loss: with one width shared by ``z`` and ``y`` the squared loss picks the
  smallest widths of the grid when the outputs are sharp, and then the ``z`` kernels of
  different centres hardly overlap and ``S(W)`` goes flat (at 27 -> 18 dimensions the
  ascent made no step at all; on Figure 11.2 (b) at n = 100, 8 data sets, the mean
  ``Error_DR`` was 0.32 with the squared loss and 0.25 with ``"kl"``).
- ``S(W)`` values with different ``(sigma, lam)`` are not comparable, so restarts (and
  candidate dimensions) are compared by the cross-validated loss at their final ``W``:
  for SCE the held-out ``cv_loss`` of LSCDE on ``z`` (with ``"squared"`` an estimate of
  ``SCE(y|z)`` plus the fit's error; with ``"kl"`` of the conditional Shannon entropy plus
  a KL term), for SMI the held-out LSMI criterion, an estimate of ``-SMI(z, y) - 1/2``.
  That is the book's "the one achieving the largest objective value is chosen" with an
  objective that does not depend on the widths.
- With ``n_components=None`` every candidate ``d_z`` is fitted and the one with the lowest
  cross-validated LSCDE criterion on ``z`` is kept, for both reducers (the paper chooses
  ``d_z`` by cross-validation; SMI itself only grows with ``d_z``, so it cannot choose).
  ``d_z = d_x`` is "no reduction" (``W = I``; the Gaussian kernels are rotation invariant).
"""

from __future__ import annotations

import numpy as np

from statrl_drake.density.base import ParamsMixin
from statrl_drake.density.validation import as_2d, check_x, check_xy, make_folds, standardiser
from statrl_drake.io import Saveable, fitted_attributes, init_params, state_array, state_number
from statrl_drake.reduction.criteria import SubspaceCriterion
from statrl_drake.reduction.grassmann import geodesic_line_search, random_projection
from statrl_drake.reduction.selection import lscde_cv, lsmi_cv, sigma_grid

__all__ = ["SCEReducer", "SMIReducer"]


def component_candidates(n_components, candidate_components, d_x: int) -> list[int]:
    """The reduced dimensions a reducer tries: ``[n_components]`` if given, else the sorted
    ``candidate_components`` (default ``1 .. d_x``); each must lie in ``[1, d_x]``."""
    if n_components is not None:
        d = n_components
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)):
            raise ValueError(f"n_components must be an int or None, got {d!r}")
        if not 1 <= int(d) <= d_x:
            raise ValueError(
                f"n_components={d} is out of range: expected 1 <= n_components <= {d_x} "
                "(the input dimension)"
            )
        return [int(d)]
    if candidate_components is None:
        return list(range(1, d_x + 1))
    dims = sorted({int(d) for d in np.atleast_1d(candidate_components)})
    if not dims or dims[0] < 1 or dims[-1] > d_x:
        raise ValueError(f"candidate_components must lie in [1, {d_x}], got {candidate_components}")
    return dims


class _SufficientReducer(ParamsMixin, Saveable):
    """Shared fitting machinery; subclasses set ``_kind`` (``"sce"`` or ``"smi"``)."""

    _kind = "sce"

    def __init__(
        self,
        n_components: int | None = None,
        n_restarts: int = 3,
        cv_every: int = 5,
        max_iter: int = 50,
        tol: float = 1e-5,
        n_centers: int = 100,
        sigma_factors=None,
        lams=None,
        n_folds: int = 5,
        candidate_components=None,
        cv_loss: str = "kl",
        random_state=None,
    ) -> None:
        self.n_components = n_components
        self.n_restarts = n_restarts
        self.cv_every = cv_every
        self.max_iter = max_iter
        self.tol = tol
        self.n_centers = n_centers
        self.sigma_factors = sigma_factors
        self.lams = lams
        self.n_folds = n_folds
        self.candidate_components = candidate_components
        self.cv_loss = cv_loss
        self.random_state = random_state

    # ------------------------------------------------------------- validation
    def _dims(self, d_x: int) -> list[int]:
        return component_candidates(self.n_components, self.candidate_components, d_x)

    def _check_params(self) -> None:
        for name in ("n_restarts", "cv_every", "max_iter", "n_centers"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name} must be an int >= 1, got {value!r}")
        if self.cv_loss not in ("kl", "squared"):
            raise ValueError(f"cv_loss must be 'kl' or 'squared', got {self.cv_loss!r}")
        if not (np.isfinite(self.tol) and self.tol >= 0):
            raise ValueError(f"tol must be finite and >= 0, got {self.tol}")
        self._factors = _grid(
            self.sigma_factors, np.logspace(-1.5, 0.0, 7), "sigma_factors", positive=True
        )
        self._lams = _grid(self.lams, np.logspace(-3, -1, 3), "lams", positive=False)

    # ---------------------------------------------------------------- fitting
    def fit(self, X, Y):
        """Find the projection; choose ``d_z`` by cross-validation when ``n_components=None``.

        Parameters
        ----------
        X : array_like (n, d_x)
        Y : array_like (n, d_y)

        Returns
        -------
        self
        """
        X, Y = check_xy(X, Y)
        self._check_params()
        n, d_x = X.shape
        dims = self._dims(d_x)
        if int(self.n_folds) < 2:
            raise ValueError(f"n_folds must be >= 2, got {self.n_folds}")
        if n < 2 * int(self.n_folds):
            raise ValueError(
                f"too few samples: n={n} cannot be split into n_folds={self.n_folds} folds of "
                f"at least 2 samples; need n >= {2 * int(self.n_folds)}"
            )
        rng = np.random.default_rng(self.random_state)
        self.x_mean_, self.x_scale_ = standardiser(X)
        y_mean, y_scale = standardiser(Y)
        Xs = (X - self.x_mean_) / self.x_scale_
        Ys = (Y - y_mean) / y_scale
        b = min(int(self.n_centers), n)
        self.centers_ = np.sort(rng.choice(n, size=b, replace=False))
        folds = make_folds(n, self.n_folds, rng)
        data = (Xs, Ys, folds)

        self.components_path_: dict[int, np.ndarray] = {}
        self.objective_path_: dict[int, float] = {}
        self.cde_cv_path_: dict[int, float] = {}
        fits = {}
        for d in dims:
            fits[d] = self._fit_dim(d, data, rng)
            self.components_path_[d] = fits[d]["W"]
            self.objective_path_[d] = fits[d]["objective"]
            self.cde_cv_path_[d] = fits[d]["cde_cv"]
        best = dims[0] if len(dims) == 1 else min(dims, key=lambda d: self.cde_cv_path_[d])
        chosen = fits[best]
        self.n_components_ = best
        self.components_ = chosen["W"]
        self.objective_ = chosen["objective"]
        self.cde_cv_score_ = chosen["cde_cv"]
        self.sigma_, self.lam_ = chosen["sigma"], chosen["lam"]
        self.n_iter_ = chosen["n_iter"]
        self.restart_objectives_ = chosen["restarts"]
        self.subspace_ = _row_basis(self.components_ / self.x_scale_[None, :])
        return self

    def _fit_dim(self, d: int, data, rng) -> dict:
        Xs = data[0]
        d_x = Xs.shape[1]
        if d == d_x:
            runs = [self._evaluate(np.eye(d_x), data) | {"n_iter": 0}]
        else:
            runs = [
                self._ascend(random_projection(d, d_x, rng), data)
                for _ in range(int(self.n_restarts))
            ]
        best = min(runs, key=lambda r: r["objective"])
        best = dict(best)
        best["restarts"] = [float(r["objective"]) for r in runs]
        Z = Xs @ best["W"].T
        if self._kind == "sce":
            best["cde_cv"] = best["objective"]
        else:
            best["cde_cv"] = float(np.min(self._cv(lscde_cv, Z, data)[0]))
        return best

    def _cv(self, fn, Z, data):
        Xs, Ys, folds = data
        sigmas = sigma_grid(Z, Ys, self.centers_, self._factors)
        if fn is lscde_cv:
            scores = fn(Z, Ys, self.centers_, sigmas, self._lams, folds, loss=self.cv_loss)
        else:
            scores = fn(Z, Ys, self.centers_, sigmas, self._lams, folds)
        return scores, sigmas

    def _evaluate(self, W: np.ndarray, data) -> dict:
        """Cross-validate ``(sigma, lam)`` at ``W``; the minimum is the comparable objective."""
        fn = lscde_cv if self._kind == "sce" else lsmi_cv
        scores, sigmas = self._cv(fn, data[0] @ W.T, data)
        if not np.any(np.isfinite(scores)):
            raise RuntimeError(f"{type(self).__name__}: no (sigma, lam) gave a finite criterion")
        i, j = np.unravel_index(np.argmin(scores), scores.shape)
        return {
            "W": W,
            "objective": float(scores[i, j]),
            "sigma": float(sigmas[i]),
            "lam": float(self._lams[j]),
        }

    def _ascend(self, W: np.ndarray, data) -> dict:
        """Natural-gradient ascent of ``S(W)`` with cross-validation every ``cv_every`` updates."""
        Xs, Ys, _ = data
        state = self._evaluate(W, data)
        crit = SubspaceCriterion(Xs, Ys, self.centers_, state["sigma"], state["lam"], self._kind)
        fresh, since_cv, step, n_iter = True, 0, 0.25, 0
        for _ in range(int(self.max_iter)):
            s0, grad = crit.value_and_grad(W)
            W_new, s1, t = geodesic_line_search(crit.value, W, grad, s0, step)
            improved = t > 0 and s1 - s0 > self.tol * max(abs(s0), 1e-12)
            if t > 0:
                W, step = W_new, max(t, 1e-3)
                n_iter += 1
                since_cv += 1
            if improved and since_cv < int(self.cv_every):
                fresh = False
                continue
            if not improved and fresh:
                break
            state = self._evaluate(W, data)
            crit = SubspaceCriterion(
                Xs, Ys, self.centers_, state["sigma"], state["lam"], self._kind
            )
            fresh, since_cv = True, 0
        if not fresh:
            state = self._evaluate(W, data)
        state["W"] = W
        state["n_iter"] = n_iter
        return state

    # ------------------------------------------------------------ save, load
    _FITTED = ("x_mean_", "x_scale_", "centers_", "components_path_", "objective_path_",
               "cde_cv_path_", "n_components_", "components_", "objective_", "cde_cv_score_",
               "sigma_", "lam_", "n_iter_", "restart_objectives_", "subspace_")  # fmt: skip

    def _state(self) -> dict:
        """Hyper-parameters and, once fitted, the projection and the fit's diagnostics."""
        return {"params": init_params(self), "fitted": fitted_attributes(self, self._FITTED)}

    @classmethod
    def _from_state(cls, state: dict):
        est = cls(**state["params"])
        fitted = state["fitted"]
        if not fitted:
            return est
        est.components_ = state_array(fitted, "components_", (None, None))
        d_z, d_x = est.components_.shape
        est.subspace_ = state_array(fitted, "subspace_", (d_z, d_x))
        est.x_mean_ = state_array(fitted, "x_mean_", (d_x,))
        est.x_scale_ = state_array(fitted, "x_scale_", (d_x,))
        if np.any(est.x_scale_ <= 0):
            raise ValueError("x_scale_ must be positive")
        est.n_components_ = state_number(fitted, "n_components_", integer=True)
        if est.n_components_ != d_z:
            raise ValueError(f"n_components_ is {est.n_components_}, components_ has {d_z} rows")
        est.centers_ = state_array(fitted, "centers_", (None,), integer=True)
        paths = [fitted[name] for name in ("components_path_", "objective_path_", "cde_cv_path_")]
        if not all(isinstance(p, dict) for p in paths):
            raise ValueError("components_path_, objective_path_, cde_cv_path_ must be dicts")
        est.components_path_ = {
            d: state_array({f"components_path_[{d}]": W}, f"components_path_[{d}]", (d, d_x))
            for d, W in paths[0].items()
        }
        est.objective_path_ = {d: float(v) for d, v in paths[1].items()}
        est.cde_cv_path_ = {d: float(v) for d, v in paths[2].items()}
        for name in ("objective_", "cde_cv_score_", "sigma_", "lam_"):
            setattr(est, name, float(fitted[name]))
        est.n_iter_ = state_number(fitted, "n_iter_", integer=True)
        est.restart_objectives_ = [float(v) for v in fitted["restart_objectives_"]]
        return est

    # -------------------------------------------------------------- inference
    def transform(self, X) -> np.ndarray:
        """``z = W (x - x_mean_) / x_scale_`` for each row, shape ``(n, n_components_)``."""
        if not hasattr(self, "components_"):
            raise RuntimeError(f"{type(self).__name__} is not fitted; call fit(X, Y) first")
        X = check_x(as_2d(X, "X"), self.components_.shape[1])
        return ((X - self.x_mean_) / self.x_scale_) @ self.components_.T

    def fit_transform(self, X, Y) -> np.ndarray:
        """``fit(X, Y).transform(X)``."""
        return self.fit(X, Y).transform(X)


class SCEReducer(_SufficientReducer):
    """Sufficient dimension reduction by least-squares SCE minimisation (book §11.2).

    Maximises ``S(W) = v-hat^T (U-hat + lam I)^-1 v-hat`` (so minimises
    ``SCE-hat = -S / 2``), the LSCDE-based estimate of the squared-loss conditional entropy
    ``SCE(y|z)`` of Tangkaratt, Xie & Sugiyama (2015), over the Grassmann manifold by
    natural-gradient steps along geodesics with a line search. See the module docstring
    for the choices made where the book is vague.

    Parameters
    ----------
    n_components : int, optional
        ``d_z``. ``None``: every value in ``candidate_components`` is fitted and the one
        with the lowest cross-validated SCE (held-out LSCDE criterion) kept.
    n_restarts : int
        Random initial ``W`` per dimension; the best cross-validated objective wins.
    cv_every : int
        Cross-validate ``(sigma, lam)`` again after this many accepted updates.
    max_iter : int
        Cap on geodesic updates per restart.
    tol : float
        Relative increase of ``S`` below which an update counts as stalled.
    n_centers : int
        Kernel centres ``B`` (subsampled training pairs).
    sigma_factors : array_like, optional
        Width grid as multiples of the median joint distance of the centres; default
        ``logspace(-1.5, 0, 7)``.
    lams : array_like, optional
        Ridge grid; default ``(1e-3, 1e-2, 1e-1)``. Kept small on purpose:
        ``S = alpha-tilde^T v-hat`` is ``-2 SCE-hat`` only while the ridge barely shrinks
        ``alpha-tilde`` (exactly at ``lam = 0``). Offered ``lam`` up to 10, cross-validation
        often chose a heavily shrunk, kernel-smoother-like fit (good as a density once
        normalised) whose ``S ~ ||v-hat||^2 / lam`` no longer tracks SCE and led the ascent
        astray: over 8 data sets of Figure 11.2 at n = 50 the mean ``Error_DR`` of SCE was
        0.29 -> 0.11 on (a) and 0.95 -> 0.63 on (b) with this grid.
    n_folds : int
        Cross-validation folds.
    candidate_components : array_like of int, optional
        Dimensions tried when ``n_components=None``; default ``1 .. d_x``.
    cv_loss : {"kl", "squared"}
        Held-out loss of the LSCDE fit on ``z`` used to choose ``(sigma, lam)``, to compare
        restarts and to choose ``d_z``: negative log-likelihood or Table 11.1's squared
        loss (see the module docstring for why ``"kl"`` is the default).
    random_state : int or numpy.random.Generator, optional
        Seeds the centres, the folds and the initial projections.

    Attributes
    ----------
    components_ : ndarray, shape ``(n_components_, d_x)``
        ``W``, orthonormal rows, acting on standardised inputs.
    subspace_ : ndarray, shape ``(n_components_, d_x)``
        Orthonormal basis of the subspace of the *original* inputs that ``z`` depends on
        (the row space of ``W diag(1 / x_scale_)``): use it for the book's ``Error_DR``.
    n_components_ : int
    objective_ : float
        Cross-validated loss at ``components_`` (lower is better): here the held-out
        ``cv_loss`` of LSCDE on ``z`` at the best ``(sigma, lam)``.
    cde_cv_score_ : float
        Cross-validated LSCDE ``cv_loss`` on ``z`` (equal to ``objective_`` for SCE).
    sigma_, lam_ : float
        The cross-validated width and ridge at ``components_``.
    n_iter_ : int
        Accepted geodesic updates of the winning restart.
    restart_objectives_ : list of float
        Final objective of every restart of the chosen dimension.
    components_path_, objective_path_, cde_cv_path_ : dict
        Per candidate dimension: ``W``, objective and LSCDE cross-validation score.
    centers_ : ndarray of int
    x_mean_, x_scale_ : ndarray (d_x,)
    """

    _kind = "sce"


class SMIReducer(_SufficientReducer):
    """Sufficient dimension reduction by least-squares SMI maximisation (book §11.2.3).

    LSDR of Suzuki & Sugiyama (2013): maximises ``S(W) = h-hat^T (H-hat + lam I)^-1 h-hat``
    (so ``SMI-hat = S / 2 - 1 / 2``), where ``H-hat`` integrates the ``y`` kernels against
    the empirical ``p(y)`` instead of the flat measure of SCE. Same optimiser, parameters
    and attributes as :class:`SCEReducer`, except that ``(sigma, lam)`` are chosen by the
    held-out LSMI criterion, ``objective_`` is that criterion at ``components_`` (an
    estimate of ``-SMI(z, y) - 1/2``, lower is better), and ``d_z`` is chosen by
    ``cde_cv_score_``, the cross-validated LSCDE ``cv_loss`` on ``z``. Unlike LSDR we share one
    width between ``z`` and ``y`` kernels (both standardised), as the SCE reducer does.
    """

    _kind = "smi"


def _grid(values, default, name: str, positive: bool) -> np.ndarray:
    grid = default if values is None else np.atleast_1d(np.asarray(values, dtype=float))
    ok = grid > 0 if positive else grid >= 0
    if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid) & ok):
        bound = "> 0" if positive else ">= 0"
        raise ValueError(
            f"{name} must be a non-empty 1-D grid of finite values {bound}, got {values}"
        )
    return grid


def _row_basis(A: np.ndarray) -> np.ndarray:
    """Orthonormal rows spanning the row space of ``A`` (full row rank assumed)."""
    q, r = np.linalg.qr(A.T)
    return (q * np.where(np.diag(r) < 0, -1.0, 1.0)).T
