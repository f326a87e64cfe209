"""K-fold cross-validation over regularisation strength and kernel width, book §2.2.4.

The samples are split into ``K`` disjoint subsets of whole episodes (the empirical
``psi-hat`` of §2.2.2 pools samples that start from the same ``(s, a)``, so each subset's
design is built from that subset alone and nothing leaks between training and hold-out
data). For every candidate ``(sigma, lam)`` the estimator is fitted on ``K - 1`` subsets and
scored by the mean squared Bellman residual ``(psi-hat^T theta - r)^2`` on the held-out one;
the candidate with the smallest average is chosen. The same criterion is used for the
fixed-point estimator, whose own objective is not a residual on new data.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from statrl_drake.data import Episodes
from statrl_drake.features.base import StateActionCopy
from statrl_drake.policies import DiscretePolicy
from statrl_drake.value.lspi import bellman_design, solve_q
from statrl_drake.value.solvers import IllConditionedWarning

__all__ = ["CrossValidation", "CVResult", "cross_validate", "episode_folds"]


@dataclass(frozen=True)
class CrossValidation:
    """What to select by CV inside :func:`statrl_drake.value.iteration.policy_iteration`.

    ``feature_factory(sigma)`` builds the features for a kernel width; ``sigmas`` and
    ``lams`` are the candidate grids; ``seed`` fixes the fold assignment.
    """

    feature_factory: Callable[[float], StateActionCopy]
    sigmas: Sequence[float]
    lams: Sequence[float]
    n_folds: int = 5
    seed: int = 0


@dataclass(frozen=True)
class CVResult:
    """Mean held-out squared Bellman residual ``scores[i, j]`` for ``sigmas[i], lams[j]``."""

    sigmas: np.ndarray
    lams: np.ndarray
    scores: np.ndarray
    best_sigma: float
    best_lam: float


def episode_folds(n_episodes: int, n_folds: int, rng: np.random.Generator) -> np.ndarray:
    """A fold index in ``0..K-1`` for each episode, balanced and randomly permuted."""
    if n_episodes < 2:
        raise ValueError(f"cross-validation needs at least 2 episodes, got {n_episodes}")
    k = min(int(n_folds), n_episodes)
    if k < 2:
        raise ValueError(f"n_folds must be >= 2, got {n_folds}")
    return rng.permutation(np.arange(n_episodes) % k)


def cross_validate(
    episodes: Episodes,
    feature_factory: Callable[[float], StateActionCopy],
    policy: DiscretePolicy,
    gamma: float,
    sigmas: Sequence[float],
    lams: Sequence[float],
    estimator: str = "bellman_residual",
    regularizer: str = "ridge",
    n_folds: int = 5,
    rng: np.random.Generator | None = None,
) -> CVResult:
    """Choose the kernel width and regularisation strength by K-fold CV (§2.2.4)."""
    sigmas = np.asarray(list(sigmas), dtype=float)
    lams = np.asarray(list(lams), dtype=float)
    if sigmas.size == 0 or lams.size == 0:
        raise ValueError("sigmas and lams must each hold at least one candidate")
    rng = np.random.default_rng(0) if rng is None else rng
    folds = episode_folds(episodes.n_episodes, n_folds, rng)
    k = int(folds.max()) + 1
    scores = np.zeros((sigmas.size, lams.size))
    with warnings.catch_warnings():
        # Small training folds are often rank-deficient; the guarded solver regularises them.
        warnings.simplefilter("ignore", IllConditionedWarning)
        for i, sigma in enumerate(sigmas):
            features = feature_factory(float(sigma))
            for fold in range(k):
                train = bellman_design(episodes[folds != fold], features, policy, gamma)
                test = bellman_design(episodes[folds == fold], features, policy, gamma)
                for j, lam in enumerate(lams):
                    theta = solve_q(train, estimator, regularizer, float(lam)).theta
                    scores[i, j] += np.mean((test.psi @ theta - test.rewards) ** 2) / k
    i_best, j_best = np.unravel_index(np.argmin(scores), scores.shape)
    return CVResult(sigmas, lams, scores, float(sigmas[i_best]), float(lams[j_best]))
