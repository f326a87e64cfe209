"""A conditional density estimator on reduced inputs: ``p-hat(y | x) = p-hat(y | W x)`` (§11.3).

:class:`ReducedDensity` chains a reducer (:class:`SCEReducer`, :class:`SMIReducer`,
:class:`FixedProjection` or ``None``) and an estimator of :mod:`statrl_drake.density`
(LSCDE, eps-KDE, ...) and has the estimator interface itself (``fit``, ``log_density``,
``score_samples``, ``score``, ``cde_error``, ``sample``), so it can serve as a transition
model anywhere a model is expected, e.g. :class:`statrl_drake.model_based.ModelEnv`. Under
sufficiency (Eq. 11.1) ``p(y|x) = p(y|z)``; ``y`` is not transformed, so densities need no
Jacobian.
"""

from __future__ import annotations

import copy

import numpy as np

from statrl_drake.density.base import DensityMixin, ParamsMixin
from statrl_drake.density.validation import as_2d, check_x, check_xy
from statrl_drake.io import Saveable, fitted_attributes, init_params, state_array, state_number

__all__ = ["FixedProjection", "ReducedDensity"]


class FixedProjection(ParamsMixin, Saveable):
    """A reducer with a given projection (the book's "True" subspace, or none at all).

    Parameters
    ----------
    components : array_like (d_z, d_x), optional
        Rows spanning the subspace of the original inputs; orthonormalised in ``fit``.
        ``None``: the identity (no reduction).

    Attributes
    ----------
    components_ : ndarray (d_z, d_x)
        Orthonormal rows (acting on the raw inputs).
    subspace_ : ndarray (d_z, d_x)
        Same as ``components_``.
    n_components_ : int
    """

    def __init__(self, components=None) -> None:
        self.components = components

    def fit(self, X, Y=None) -> FixedProjection:
        X = as_2d(X, "X")
        d_x = X.shape[1]
        if self.components is None:
            W = np.eye(d_x)
        else:
            W = np.atleast_2d(np.asarray(self.components, dtype=float))
            if W.ndim != 2 or W.shape[1] != d_x or W.shape[0] > d_x:
                raise ValueError(
                    f"components has shape {W.shape}, expected (d_z, {d_x}) with d_z <= {d_x}"
                )
            if not np.all(np.isfinite(W)) or np.linalg.matrix_rank(W) < W.shape[0]:
                raise ValueError("components must be finite with linearly independent rows")
            q, r = np.linalg.qr(W.T)
            W = (q * np.where(np.diag(r) < 0, -1.0, 1.0)).T
        self.components_ = W
        self.subspace_ = W
        self.n_components_ = W.shape[0]
        return self

    def transform(self, X) -> np.ndarray:
        if not hasattr(self, "components_"):
            raise RuntimeError("FixedProjection is not fitted; call fit(X, Y) first")
        return check_x(X, self.components_.shape[1]) @ self.components_.T

    def _state(self) -> dict:
        return {"params": init_params(self), "fitted": fitted_attributes(self, ["components_"])}

    @classmethod
    def _from_state(cls, state: dict) -> FixedProjection:
        est = cls(**state["params"])
        if state["fitted"]:
            W = state_array(state["fitted"], "components_", (None, None))
            est.components_ = est.subspace_ = W
            est.n_components_ = W.shape[0]
        return est


class ReducedDensity(DensityMixin, Saveable):
    """Dimension reduction followed by conditional density estimation (e.g. SCE-LSCDE).

    Parameters
    ----------
    reducer : object or None
        Unfitted reducer with ``fit(X, Y)`` and ``transform(X)`` (copied, never mutated).
        ``None``: no reduction.
    estimator : object
        Unfitted conditional density estimator with ``fit``, ``log_density``, ``sample``
        and, for :meth:`cde_error`, ``cde_error`` (copied, never mutated).
    prefit : bool
        ``True``: ``reducer`` is already fitted and is used as it is (a copy); ``fit`` then
        fits only the estimator. Lets one reducer fit serve several estimators.
    select : {"reducer", "estimator"}
        How ``d_z`` is chosen when the reducer chose among several (``n_components=None``):
        ``"reducer"`` keeps the reducer's choice; ``"estimator"`` fits the estimator on the
        ``z`` of every candidate in ``reducer.components_path_`` and keeps the one with the
        lowest cross-validation loss ``min(estimator.cv_losses_)`` (the estimator must
        cross-validate; Table 11.2 chooses ``d_z`` per estimator this way). An estimator
        with ``cv_loss="auto"`` (eps-KDE) that settles on different criteria for different
        ``z`` is refitted with the log-loss on every ``z``, so the scores compared are of
        one criterion.

    Attributes
    ----------
    reducer_ : fitted reducer
    estimator_ : fitted estimator on ``z = reducer_.transform(x)``
    n_components_ : int
    selection_scores_ : dict or None
        ``d_z -> min(cv_losses_)`` of the estimator, when ``select="estimator"``.
    """

    def __init__(self, reducer, estimator, select: str = "reducer", prefit: bool = False) -> None:
        self.reducer = reducer
        self.estimator = estimator
        self.select = select
        self.prefit = prefit

    def fit(self, X, Y) -> ReducedDensity:
        """Fit the reducer on ``(X, Y)``, then the estimator on ``(W x, Y)``."""
        X, Y = check_xy(X, Y)
        if self.select not in ("reducer", "estimator"):
            raise ValueError(f"select must be 'reducer' or 'estimator', got {self.select!r}")
        for name in ("fit", "log_density", "sample"):
            if not callable(getattr(self.estimator, name, None)):
                raise TypeError(f"estimator must have a {name} method")
        reducer = FixedProjection() if self.reducer is None else copy.deepcopy(self.reducer)
        if not self.prefit:
            reducer = reducer.fit(X, Y)
        elif not hasattr(reducer, "components_"):
            raise ValueError("prefit=True needs a fitted reducer (components_ missing)")
        self.reducer_ = reducer
        self.selection_scores_ = None
        path = getattr(self.reducer_, "components_path_", None)
        if self.select == "estimator" and path and len(path) > 1:
            self._select_by_estimator(X, Y, path)
        else:
            self.estimator_ = copy.deepcopy(self.estimator).fit(self.reducer_.transform(X), Y)
        self.n_components_ = int(self.reducer_.components_.shape[0])
        self.d_x_ = X.shape[1]
        return self

    def _select_by_estimator(self, X, Y, path: dict) -> None:
        fits, scores = {}, {}
        chosen = self.reducer_.components_
        for d, W in path.items():
            self.reducer_.components_ = W
            est = copy.deepcopy(self.estimator).fit(self.reducer_.transform(X), Y)
            cv = _cv_losses(est)
            if cv is None:
                self.reducer_.components_ = chosen
                raise ValueError(
                    "select='estimator' needs an estimator that cross-validates (cv_losses_)"
                )
            fits[d], scores[d] = est, float(np.min(cv))
        losses = {getattr(est, "cv_loss_", None) for est in fits.values()}
        if len(losses) > 1 and getattr(self.estimator, "cv_loss", None) == "auto":
            # "auto" chose the log-loss on some z and the squared loss on others: their
            # scores are not comparable, so every z is scored by the log-loss.
            for d, est in fits.items():
                if est.cv_loss_ != "kl":
                    self.reducer_.components_ = path[d]
                    kl = copy.deepcopy(self.estimator)
                    kl.cv_loss = "kl"
                    fits[d] = kl.fit(self.reducer_.transform(X), Y)
                    scores[d] = float(np.min(_cv_losses(fits[d])))
        best = min(scores, key=scores.get)
        self.reducer_.components_ = path[best]
        if hasattr(self.reducer_, "n_components_"):
            self.reducer_.n_components_ = best
        if hasattr(self.reducer_, "subspace_") and hasattr(self.reducer_, "x_scale_"):
            q, r = np.linalg.qr((path[best] / self.reducer_.x_scale_[None, :]).T)
            self.reducer_.subspace_ = (q * np.where(np.diag(r) < 0, -1.0, 1.0)).T
        self.estimator_ = fits[best]
        self.selection_scores_ = scores

    _FITTED = ("reducer_", "estimator_", "n_components_", "d_x_", "selection_scores_")

    def _state(self) -> dict:
        """The reducer and the estimator (unfitted and fitted), as their own states."""
        return {"params": init_params(self), "fitted": fitted_attributes(self, self._FITTED)}

    @classmethod
    def _from_state(cls, state: dict) -> ReducedDensity:
        est = cls(**state["params"])
        fitted = state["fitted"]
        if not fitted:
            return est
        est.reducer_, est.estimator_ = fitted["reducer_"], fitted["estimator_"]
        if not hasattr(est.reducer_, "components_"):
            raise ValueError("reducer_ must be a fitted reducer")
        est.d_x_ = state_number(fitted, "d_x_", integer=True)
        est.n_components_ = state_number(fitted, "n_components_", integer=True)
        if est.reducer_.components_.shape != (est.n_components_, est.d_x_):
            raise ValueError(
                f"reducer_ projects {est.reducer_.components_.shape[1]} inputs to "
                f"{est.reducer_.components_.shape[0]}, expected {est.d_x_} to "
                f"{est.n_components_}"
            )
        scores = fitted["selection_scores_"]
        est.selection_scores_ = None if scores is None else dict(scores)
        return est

    def _z(self, X) -> np.ndarray:
        if not hasattr(self, "estimator_"):
            raise RuntimeError("ReducedDensity is not fitted; call fit(X, Y) first")
        return self.reducer_.transform(check_x(X, self.d_x_))

    def transform(self, X) -> np.ndarray:
        """The reduced inputs ``z`` of ``X``."""
        return self._z(X)

    def log_density(self, X, Y) -> np.ndarray:
        """``log p-hat(y_i | z_i)`` with ``z_i = W x_i``, shape ``(n,)``."""
        return self.estimator_.log_density(self._z(X), Y)

    def score_samples(self, X, Y) -> np.ndarray:
        """Alias of :meth:`log_density`."""
        return self.log_density(X, Y)

    def cde_error(self, X, Y) -> float:
        """The estimator's Table 11.1 error on ``(W x, y)`` (lower is better)."""
        return float(self.estimator_.cde_error(self._z(X), Y))

    def sample(self, X, rng=None) -> np.ndarray:
        """Draw ``y ~ p-hat(y | W x_i)`` for each row of ``X``, shape ``(n, d_y)``."""
        return self.estimator_.sample(self._z(X), rng)


def _cv_losses(est):
    """The held-out losses of a cross-validated fit (``cv_losses_``; ``cv_scores_`` for an
    estimator of another package that keeps the older name), ``None`` if it has neither."""
    if getattr(est, "cv_losses_", None) is not None:
        return est.cv_losses_
    return vars(est).get("cv_scores_", None)
