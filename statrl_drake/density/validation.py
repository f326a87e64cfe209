"""Input checks and small utilities shared by the estimators of :mod:`statrl_drake.density`
and :mod:`statrl_drake.reduction` (as scikit-learn's ``utils.validation``).

Every check raises ``ValueError`` naming the argument and what was expected.
"""

from __future__ import annotations

import numpy as np

from statrl_drake.io import Fitted

__all__ = [
    "STANDARDISATION",
    "as_2d",
    "check_fitted",
    "check_x",
    "check_xy",
    "make_folds",
    "positive_grid",
    "standardiser",
]


def check_xy(X, Y) -> tuple[np.ndarray, np.ndarray]:
    """Validate a training pair: 2-D float arrays, same rows, finite, at least 2 rows."""
    X = as_2d(X, "X")
    Y = as_2d(Y, "Y")
    if X.shape[0] != Y.shape[0]:
        raise ValueError(f"X has {X.shape[0]} rows but Y has {Y.shape[0]}; expected equal")
    if X.shape[0] < 2:
        raise ValueError(f"need at least 2 samples, got {X.shape[0]}")
    return X, Y


def check_x(X, d: int, name: str = "X") -> np.ndarray:
    """Validate a query array against the fitted dimension ``d``."""
    X = as_2d(X, name)
    if X.shape[1] != d:
        raise ValueError(f"{name} has shape {X.shape}, expected (n, {d}) as in fit")
    return X


def as_2d(A, name: str) -> np.ndarray:
    """``A`` as a finite 2-D float array ``(n, d)`` with ``d >= 1``."""
    A = np.asarray(A, dtype=float)
    if A.ndim == 1:
        raise ValueError(
            f"{name} has shape {A.shape}, expected a 2-D array (n, d); "
            "reshape(-1, 1) for one feature"
        )
    if A.ndim != 2 or A.shape[1] == 0:
        raise ValueError(f"{name} has shape {A.shape}, expected a 2-D array (n, d)")
    if not np.all(np.isfinite(A)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return A


def standardiser(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-column mean and standard deviation (1 for constant columns)."""
    mean = A.mean(axis=0)
    scale = A.std(axis=0)
    return mean, np.where(scale > 0, scale, 1.0)


def make_folds(n: int, n_folds: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Random split of ``range(n)`` into ``n_folds`` near-equal held-out folds."""
    if int(n_folds) < 2:
        raise ValueError(f"n_folds must be >= 2, got {n_folds}")
    if n < n_folds:
        raise ValueError(f"cannot cross-validate {n} samples with n_folds={n_folds}")
    return [np.sort(f) for f in np.array_split(rng.permutation(n), int(n_folds))]


def positive_grid(values, name: str) -> np.ndarray:
    """``values`` as a non-empty 1-D float grid, every entry finite and > 0."""
    grid = np.atleast_1d(np.asarray(values, dtype=float))
    if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid) & (grid > 0)):
        raise ValueError(f"{name} must be finite and > 0, got {values}")
    return grid


def check_fitted(est, attr: str) -> None:
    """``RuntimeError`` unless ``est`` has the fitted attribute ``attr``."""
    if not hasattr(est, attr):
        raise RuntimeError(f"{type(est).__name__} is not fitted; call fit(X, Y) first")


STANDARDISATION = {
    "x_mean_": Fitted("array", ("dx",)),
    "x_scale_": Fitted("array", ("dx",), positive=True),
    "y_mean_": Fitted("array", ("dy",)),
    "y_scale_": Fitted("array", ("dy",), positive=True),
}
"""The declared fitted state of a per-coordinate standardisation (:func:`standardiser` of
the inputs and the outputs), for an estimator's ``FITTED`` (:class:`statrl_drake.io.Saveable`);
the dimensions ``dx`` and ``dy`` are bound by the attributes declared before it."""
