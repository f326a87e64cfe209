"""Meta-estimators: a conditional density estimator fitted on a subsample, or in other units.

Both follow the scikit-learn meta-estimator contract: the wrapped ``estimator`` is a
hyper-parameter (so :func:`~statrl_drake.density.clone` clones it and ``get_params``
lists its parameters as ``"estimator__<name>"``), ``fit`` fits a clone of it,
``estimator_``, and prediction (``log_density``, ``score_samples``, ``score``,
``cde_error``, ``sample``) goes through that clone. The fitted model's own attributes are
read from ``estimator_`` (:func:`innermost` follows nested wrappers).
"""

from __future__ import annotations

import numpy as np

from statrl_drake.density.base import DensityMixin, clone
from statrl_drake.density.registry import register
from statrl_drake.density.validation import check_fitted, check_xy
from statrl_drake.io import Fitted, Saveable
from statrl_drake.rollout import check_count

__all__ = ["FitOnSubsample", "InUnits", "innermost"]


class _Wrapper(DensityMixin, Saveable):
    """Prediction through ``estimator_``, mapped by :meth:`_x` and :meth:`_y` (identity)."""

    def _x(self, X) -> np.ndarray:
        return np.asarray(X, dtype=float)

    def _fitted(self):
        check_fitted(self, "estimator_")
        return self.estimator_

    def log_density(self, X, Y) -> np.ndarray:
        """``log p-hat(y_i | x_i)`` of the fitted model, shape ``(n,)``."""
        return self._fitted().log_density(self._x(X), Y)

    def score_samples(self, X, Y) -> np.ndarray:
        """Alias of :meth:`log_density`."""
        return self.log_density(X, Y)

    def cde_error(self, X, Y) -> float:
        """The fitted model's held-out squared-loss error (Table 11.1; lower is better)."""
        return float(self._fitted().cde_error(self._x(X), Y))

    def sample(self, X, rng=None) -> np.ndarray:
        """Draws ``y ~ p-hat(y | x_i)`` of the fitted model (its random numbers)."""
        return self._fitted().sample(self._x(X), rng)

    FITTED = {"estimator_": Fitted("object")}

    def _restore(self) -> None:
        if type(self.estimator_) is not type(self.estimator):
            raise ValueError(
                f"estimator_ is a {type(self.estimator_).__name__}, expected "
                f"{type(self.estimator).__name__}"
            )


@register("fit_on_subsample")
class FitOnSubsample(_Wrapper):
    """An estimator fitted to ``n_samples`` pairs drawn without replacement from those
    given (all of them when there are fewer).

    Parameters
    ----------
    estimator : estimator
        The conditional density estimator to fit (cloned by ``fit``).
    n_samples : int
        The largest number of pairs it is fitted to.
    random_state : int or numpy.random.Generator, optional
        Seeds the subsample: the rows kept are ``sort(default_rng(random_state).choice(n,
        n_samples, replace=False))``.

    Attributes
    ----------
    estimator_ : estimator
        The fitted clone of ``estimator``.

    Examples
    --------
    >>> from statrl_drake.density import LSCDE
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, (300, 1)); Y = X + 0.1 * rng.standard_normal((300, 1))
    >>> model = FitOnSubsample(LSCDE(n_centers=30, random_state=0), 100, 1).fit(X, Y)
    >>> model.sample(np.zeros((2, 1)), rng=0).shape
    (2, 1)
    """

    def __init__(self, estimator, n_samples: int = 1000, random_state=None) -> None:
        self.estimator = estimator
        self.n_samples = n_samples
        self.random_state = random_state

    def fit(self, X, Y) -> FitOnSubsample:
        """Fit a clone of ``estimator`` to the subsample; returns ``self``."""
        X, Y = check_xy(X, Y)
        n = check_count("n_samples", self.n_samples)
        if X.shape[0] > n:
            rng = np.random.default_rng(self.random_state)
            keep = np.sort(rng.choice(X.shape[0], n, False))
            X, Y = X[keep], Y[keep]
        self.estimator_ = _fit(clone(self.estimator), X, Y)
        return self


@register("in_units")
class InUnits(_Wrapper):
    """An estimator fitted and sampled on data multiplied by ``factor`` (e.g. degrees for
    data in radians, ``factor = 180 / pi``).

    Inputs and outputs are multiplied by ``factor`` on the way in, draws divided on the way
    out, and ``log_density`` gains the Jacobian ``d_y log factor``, so the model is a
    density in the data's own units. An estimator that standardises its data is unchanged
    by the factor; one that does not (``LSCDE(standardize=False)``) sees the scaled units
    (its width grid and ``lam`` are then relative to them).

    Parameters
    ----------
    estimator : estimator
        The conditional density estimator to fit (cloned by ``fit``).
    factor : float
        The positive scale from the data's units to the estimator's.

    Attributes
    ----------
    estimator_ : estimator
        The fitted clone of ``estimator`` (in the scaled units).

    Examples
    --------
    >>> from statrl_drake.density import LSCDE
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, (200, 1)); Y = X + 0.1 * rng.standard_normal((200, 1))
    >>> deg = InUnits(LSCDE(n_centers=30, random_state=0), 180 / np.pi).fit(X, Y)
    >>> plain = LSCDE(n_centers=30, random_state=0).fit(X, Y)
    >>> bool(np.allclose(deg.log_density(X[:3], Y[:3]), plain.log_density(X[:3], Y[:3])))
    True
    """

    def __init__(self, estimator, factor: float = 180.0 / np.pi) -> None:
        self.estimator = estimator
        self.factor = factor

    def _check_factor(self) -> float:
        f = self.factor
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not (np.isfinite(f) and f > 0):
            raise ValueError(f"factor must be a finite number > 0, got {f!r}")
        return float(f)

    def _x(self, X) -> np.ndarray:
        return self._check_factor() * np.asarray(X, dtype=float)

    def fit(self, X, Y) -> InUnits:
        """Fit a clone of ``estimator`` to ``(factor X, factor Y)``; returns ``self``."""
        X, Y = check_xy(X, Y)
        f = self._check_factor()
        self.estimator_ = _fit(clone(self.estimator), f * X, f * Y)
        return self

    def log_density(self, X, Y) -> np.ndarray:
        """``log p-hat(y_i | x_i)`` in the data's units: the fitted model's at
        ``(factor x, factor y)`` plus ``d_y log factor``."""
        f = self._check_factor()
        Y = np.asarray(Y, dtype=float)
        d = Y.shape[1] if Y.ndim == 2 else 0
        return self._fitted().log_density(f * np.asarray(X, dtype=float), f * Y) + d * np.log(f)

    def cde_error(self, X, Y) -> float:
        """Table 11.1's squared-loss error in the data's units: ``p-hat`` scales by
        ``factor^d_y``, the error (an integral over ``y`` of ``p-hat^2`` and a mean of
        ``p-hat``) by the same factor."""
        f = self._check_factor()
        Y = np.asarray(Y, dtype=float)
        inner = self._fitted().cde_error(f * np.asarray(X, dtype=float), f * Y)
        return float(inner * f ** Y.shape[1])

    def sample(self, X, rng=None) -> np.ndarray:
        """Draws of the fitted model at ``factor x``, divided by ``factor``."""
        return self._fitted().sample(self._x(X), rng) / self._check_factor()


def _fit(model, X, Y):
    fitted = model.fit(X, Y)
    if fitted is not model:
        raise TypeError(f"{type(model).__name__}.fit must return self")
    return model


def innermost(model):
    """The fitted model inside nested :class:`FitOnSubsample` / :class:`InUnits` wrappers
    (``model`` itself when it is not one); ``RuntimeError`` if a wrapper is not fitted."""
    while isinstance(model, _Wrapper):
        model = model._fitted()
    return model
