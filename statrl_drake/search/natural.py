"""Natural policy gradients (book §7.3; Kakade 2002, Peters & Schaal 2008).

The natural gradient is the steepest-ascent direction when parameter changes are measured
by the KL divergence between trajectory distributions, ``dtheta^T F dtheta``, with the
Fisher information matrix of ``p(h | theta)``:

    F = E[grad log p(h|theta) grad log p(h|theta)^T],   grad log p(h|theta) = sum_t grad log pi

(the transition densities do not depend on ``theta``). The update is
``theta <- theta + eps F^-1 grad J`` (§7.3.1).

Fisher estimators (``estimator=``):

- ``"trajectory"`` (default, the book's): ``F = (1/N) sum_n g_n g_n^T`` with
  ``g_n = sum_t grad log pi(a_{t,n}|s_{t,n})``, the sample average of §7.3.1.
- ``"per_step"``: ``F = (1/N) sum_n sum_t grad log pi_{t,n} grad log pi_{t,n}^T``. The cross
  terms ``t != t'`` of the trajectory form have mean zero (the later score has zero mean
  given the past), so both estimate the same ``F``; this one has lower variance and is
  positive definite with fewer episodes (``N T >= P`` instead of ``N >= P``).

The natural gradient does not depend on how the policy is parameterised: for
``theta = theta(phi)`` with Jacobian ``J``, ``J F_phi^-1 g_phi = F_theta^-1 g_theta``, for
the sample estimates too. The optimal baseline breaks this slightly (its ``||g||^2`` is a
Euclidean norm in parameter space); no baseline or a constant one keeps it exact.

With importance weights (sample reuse) both are weighted like the gradient,
``(1/N) sum_n w_n (...)``, which estimates the target policy's ``F``.

The solve ``(F + lam I)^-1 g`` goes through
:func:`statrl_drake.value.solvers.guarded_solve`: a singular or ill-conditioned ``F``
(e.g. fewer episodes than parameters, or ``sigma -> 0``) gets a small ridge and an
:class:`~statrl_drake.value.solvers.IllConditionedWarning` saying so, never a silent NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from statrl_drake.search.common import GradientEstimate, scaled_estimate, unscale
from statrl_drake.value.solvers import guarded_solve

__all__ = [
    "FISHER_ESTIMATORS",
    "NaturalGradientEstimate",
    "fisher_information",
    "natural_direction",
    "natural_gradient",
    "scaled_fisher",
]

FISHER_ESTIMATORS = ("trajectory", "per_step")


@dataclass(frozen=True)
class NaturalGradientEstimate(GradientEstimate):
    """A natural-gradient estimate: ``grad`` is ``(F + lam I)^-1 g``.

    It has the attributes of :class:`~statrl_drake.search.common.GradientEstimate`, and:

    Attributes
    ----------
    vanilla : numpy.ndarray, shape (P,)
        The ordinary REINFORCE estimate ``g``.
    fisher : numpy.ndarray, shape (P, P)
        The estimated Fisher information ``F`` (without ``lam``).
    condition : float
        Condition number of ``F + lam I``.
    jitter : float
        Extra ridge the guarded solve had to add (0 if ``F + lam I`` was well-conditioned).
    """

    vanilla: np.ndarray | None = None
    fisher: np.ndarray | None = None
    condition: float = 1.0
    jitter: float = 0.0


def check_estimator(estimator: str) -> None:
    if estimator not in FISHER_ESTIMATORS:
        raise ValueError(f"fisher estimator must be one of {FISHER_ESTIMATORS}, got {estimator!r}")


def scaled_fisher(scores: np.ndarray, per_step: np.ndarray, weights, estimator: str) -> np.ndarray:
    """``F`` from precomputed scores: ``scores (N, P)`` (sums over t), ``per_step (N, T, P)``,
    and per-episode ``weights (N,)`` in any common scale (``None``: all 1)."""
    check_estimator(estimator)
    n = scores.shape[0]
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    if estimator == "trajectory":
        return np.einsum("n,np,nq->pq", w, scores, scores) / n
    return np.einsum("n,ntp,ntq->pq", w, per_step, per_step) / n


def fisher_information(
    episodes, policy, log_weights=None, estimator: str = "trajectory"
) -> np.ndarray:
    """The sample Fisher information matrix of the trajectory distribution (§7.3.1).

    Parameters
    ----------
    episodes : Episodes
    policy
        A policy with ``grad_log_prob``, at the parameters where ``F`` is wanted.
    log_weights : array_like, shape (N,), optional
        Per-episode log importance weights, for episodes from other policies.
    estimator : {"trajectory", "per_step"}
        See the module docstring; ``"trajectory"`` is the book's.

    Returns
    -------
    numpy.ndarray, shape (P, P)
    """
    check_estimator(estimator)
    _, _, per_step, w, m, _ = scaled_estimate(episodes, policy, 1.0, "none", log_weights)
    f = scaled_fisher(
        per_step.sum(axis=1), per_step, w if log_weights is not None else None, estimator
    )
    return unscale(f, m, "Fisher matrix")


def natural_direction(grad, fisher, lam: float = 0.0) -> np.ndarray:
    """``(F + lam I)^-1 g``, by the guarded solve (a warning, not a NaN, if ill-conditioned)."""
    return _solve(grad, fisher, lam)[0]


def _solve(grad, fisher, lam: float):
    if not (np.isfinite(lam) and lam >= 0):
        raise ValueError(f"lam must be a finite number >= 0, got {lam}")
    g = np.asarray(grad, dtype=float)
    f = np.asarray(fisher, dtype=float)
    if f.shape != (g.size, g.size):
        raise ValueError(f"fisher has shape {f.shape}, expected ({g.size}, {g.size}) to match grad")
    return guarded_solve(f + lam * np.eye(g.size), g, name="Fisher information matrix")


def natural_gradient(
    episodes,
    policy,
    gamma: float,
    baseline: str | float = "optimal",
    log_weights=None,
    fisher: str = "trajectory",
    lam: float = 0.0,
) -> NaturalGradientEstimate:
    """The natural policy gradient ``(F + lam I)^-1 g`` from one batch of episodes (§7.3.1).

    ``g`` is :func:`~statrl_drake.search.reinforce.reinforce_gradient` (with ``baseline``
    and ``log_weights``) and ``F`` is :func:`fisher_information` on the same episodes.

    Parameters
    ----------
    episodes, policy, gamma, baseline, log_weights
        As for :func:`~statrl_drake.search.reinforce.reinforce_gradient`.
    fisher : {"trajectory", "per_step"}
        The Fisher estimator.
    lam : float
        Ridge ``lam >= 0`` added to ``F`` (0: the book's plain inverse).

    Returns
    -------
    NaturalGradientEstimate
    """
    terms, xi, per_step, w, m, ess = scaled_estimate(episodes, policy, gamma, baseline, log_weights)
    weights = w if log_weights is not None else None
    f_scaled = scaled_fisher(per_step.sum(axis=1), per_step, weights, fisher)
    vanilla = unscale(terms.mean(axis=0), m, "gradient")
    f = unscale(f_scaled, m, "Fisher matrix")
    direction, info = _solve(vanilla, f, lam)
    return NaturalGradientEstimate(
        grad=direction,
        baseline=xi,
        n_samples=episodes.n_episodes,
        effective_sample_size=ess,
        max_log_weight=0.0 if log_weights is None else m,
        per_episode=unscale(terms, m, "gradient"),
        vanilla=vanilla,
        fisher=f,
        condition=info.condition,
        jitter=info.jitter,
    )
