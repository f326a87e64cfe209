"""Active learning of sampling policies, and active policy iteration, book ch. 5.

**The criterion** (§5.1.2-5.1.3, after Sugiyama 2006). The Bellman-residual fit of a policy
``pi`` from episodes of a sampling policy ``pi~`` is linear in the rewards,
``theta-hat = L-hat r`` with

    L-hat = (Psi-hat^T W Psi-hat + delta I)^-1 Psi-hat^T W,   W = diag(w_{t,n}),

``w_{t,n} = prod_{t'<=t} pi(a_t'|s_t') / pi~(a_t'|s_t')`` the per-decision importance weight
and ``delta = 1e-3`` the book's regularisation of the inverse. For an approximately correct
model and reward noise of a common variance ``sigma^2``, the part of the expected
generalisation error that depends on ``pi~`` is ``sigma^2 tr(U L-hat L-hat^T)``, where
``U = E_pi[(1/T) sum_t psi-hat psi-hat^T]``. Replacing ``U`` by its importance-weighted sample
mean

    U-hat = (1/(NT)) sum_{n,t} w_{t,n} psi-hat(s_{t,n}, a_{t,n}) psi-hat(s_{t,n}, a_{t,n})^T

gives ``J = tr(U-hat L-hat L-hat^T)``, computed from states and actions only: no reward is
needed, so a sampling policy can be chosen before the expensive rewards are gathered.
``J`` drops ``sigma^2``, the bias and the model error, so only its profile over candidate
policies means anything, not its level.

**Designing the sampling policy** (§5.1.4, :func:`estimate_j`). For ``K`` candidates, draw
``N`` reward-free episodes with each, estimate ``U-hat`` from all ``K N`` of them (each
weighted against its own candidate), ``L-hat_k`` from candidate ``k``'s, and
``J_k = tr(U-hat L-hat_k L-hat_k^T)``; repeat the draws and average; choose ``argmin_k J_k``.

**Active policy iteration** (§5.2, :func:`active_policy_iteration`): sample-reuse policy
iteration (:func:`~statrl_drake.value.sample_reuse.srpi`, ``nu`` by IWCV every round) in
which round ``l``'s episodes come from the candidate of least ``J`` among the
epsilon-greedy versions of the current greedy policy with
``epsilon = 0.15 / l + {0, 0.15, 0.5, 0.85}`` (capped at 1); the current evaluation policy
is the first of them. Passive learning is the same loop sampling with the current policy.

Choices where the book is terse (following Akiyama, Hachiya & Sugiyama 2010, "Efficient
exploration through active learning for value function approximation in reinforcement
learning"):

- ``psi-hat`` is that of :class:`~statrl_drake.value.sample_reuse.ReuseStore`: the
  next-state term is the expectation under the evaluated policy, averaged over the samples
  that share ``(s, a)``; ``U-hat``'s pools over all the samples it uses, ``L-hat_k``'s over the
  samples ``L-hat_k`` is fitted on.
- In active policy iteration "the previously collected samples are used for active learning
  too": round ``l``'s ``L-hat_k`` is the operator of the fit the round will make, on every
  episode kept so far plus candidate ``k``'s new ones (all weighted against ``pi_l``), and
  ``U-hat`` pools the kept episodes with all candidates' draws.
- ``W`` holds the raw (unflattened, unnormalised) weights, so ``delta`` acts on the book's
  unnormalised ``Psi^T W Psi``; ``nu`` flattens them in ``L-hat`` when asked.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from statrl_drake.data import Episodes
from statrl_drake.features.base import StateActionCopy
from statrl_drake.policies import DiscretePolicy, EpsilonGreedyPolicy
from statrl_drake.value.sample_reuse import (
    NU_GRID,
    ReuseStore,
    SRPIResult,
    exact_psi,
    flat_log_weights,
    srpi,
)

__all__ = [
    "BOOK_DELTA",
    "EPSILON_OFFSETS",
    "ActivePIResult",
    "JResult",
    "active_policy_iteration",
    "epsilon_candidates",
    "estimate_j",
    "exact_u",
    "j_criterion",
    "ls_operator",
    "u_hat",
    "weighted_fit",
]

BOOK_DELTA = 1e-3
"""Added to the diagonal of ``Psi^T W Psi`` before inverting (§5.1.5)."""

EPSILON_OFFSETS: tuple[float, ...] = (0.0, 0.15, 0.5, 0.85)
"""Round ``l``'s candidates: epsilon-greedy with ``0.15 / l`` plus these (§5.2.2)."""


def _weights(log_w: np.ndarray, name: str = "log_w") -> np.ndarray:
    log_w = np.asarray(log_w, dtype=float)
    if np.any(np.isnan(log_w)) or np.any(log_w == np.inf):
        raise ValueError(f"{name} contains NaN or +inf")
    with np.errstate(over="ignore"):
        w = np.exp(log_w)
    if not np.all(np.isfinite(w)):
        raise FloatingPointError(
            f"{name}: an importance weight overflows a float (largest log-weight "
            f"{float(np.max(log_w)):.4g}); the sampling policy is too far from the evaluated one"
        )
    return w


def ls_operator(psi: np.ndarray, log_w: np.ndarray, delta: float = BOOK_DELTA) -> np.ndarray:
    """``L-hat = (Psi^T W Psi + delta I)^-1 Psi^T W``, shape ``(B, n)`` (§5.1.4 step 4).

    ``psi`` is ``(n, B)``, ``log_w`` the ``(n,)`` log-weights (``-inf`` is a weight of 0).
    """
    psi = np.asarray(psi, dtype=float)
    if psi.ndim != 2:
        raise ValueError(f"psi has shape {psi.shape}, expected (n_rows, n_features)")
    w = _weights(log_w)
    if w.shape != (psi.shape[0],):
        raise ValueError(f"log_w has shape {w.shape}, expected ({psi.shape[0]},) to match psi")
    if not (np.isfinite(delta) and delta > 0):
        raise ValueError(f"delta must be positive, got {delta}")
    psi_w = psi.T * w  # Psi^T W
    gram = psi_w @ psi + delta * np.eye(psi.shape[1])
    out = np.linalg.solve(gram, psi_w)
    if not np.all(np.isfinite(out)):
        raise FloatingPointError("L-hat is not finite")
    return out


def u_hat(psi: np.ndarray, log_w: np.ndarray) -> np.ndarray:
    """``U-hat = (1/n) sum_i w_i psi_i psi_i^T`` (§5.1.3), ``(B, B)``."""
    psi = np.asarray(psi, dtype=float)
    w = _weights(log_w)
    if w.shape != (psi.shape[0],):
        raise ValueError(f"log_w has shape {w.shape}, expected ({psi.shape[0]},) to match psi")
    return (psi.T * w) @ psi / psi.shape[0]


def j_criterion(u: np.ndarray, operator: np.ndarray) -> float:
    """``J = tr(U L L^T)`` without forming ``L L^T``."""
    return float(np.sum((u @ operator) * operator))


def exact_u(mdp, features: StateActionCopy, policy, horizon: int) -> np.ndarray:
    """The matrix ``U`` of eq. (5.1) on a finite MDP, with the exact ``psi`` (as in
    :func:`~statrl_drake.value.sample_reuse.generalization_error`): the occupancy of
    ``pi``'s steps ``1..T`` from the initial distribution weighting ``psi psi^T``."""
    psi, occupancy = exact_psi(mdp, features, policy, horizon)
    return np.einsum("sa,sab,sac->bc", occupancy / int(horizon), psi, psi)


def weighted_fit(
    episodes: Episodes | Sequence[Episodes],
    features: StateActionCopy,
    policy: DiscretePolicy,
    gamma: float,
    delta: float = BOOK_DELTA,
    nu: float = 1.0,
    pool_same_state_action: bool = True,
) -> np.ndarray:
    """``theta-hat = L-hat r``: the fit whose operator :func:`estimate_j` scores."""
    store = ReuseStore(features, pool_same_state_action)
    for batch in [episodes] if isinstance(episodes, Episodes) else episodes:
        store.add(batch)
    ev = store.evaluate(policy)
    psi = store.psi(ev, gamma)
    return ls_operator(psi, flat_log_weights(ev.log_w, nu), delta) @ store.data()["rewards"]


@dataclass(frozen=True)
class JResult:
    """The criterion of every candidate: ``j[k]`` the mean over draws of ``j_draws[:, k]``,
    ``best`` the index of the least ``J`` (ties to the lowest index)."""

    j: np.ndarray
    j_draws: np.ndarray
    best: int


def estimate_j(
    features: StateActionCopy,
    policy: DiscretePolicy,
    candidates: Sequence[DiscretePolicy],
    collect: Callable[[DiscretePolicy, int, int], Episodes],
    gamma: float,
    n_draws: int = 5,
    previous: Sequence[Episodes] = (),
    delta: float = BOOK_DELTA,
    nu: float = 1.0,
    pool_same_state_action: bool = True,
) -> JResult:
    """``J_k`` of each sampling-policy candidate for evaluating ``policy`` (§5.1.4 steps 2-5).

    ``collect(candidate, k, draw)`` returns the candidate's reward-free episodes (their
    rewards, if any, are never read; ``logp_behavior`` is needed). ``previous`` are episodes
    already kept (with their own behaviour log-probabilities), which every candidate's fit
    would reuse. ``nu`` flattens the weights of ``L-hat`` (1: the book's).
    """
    if not candidates:
        raise ValueError("candidates must hold at least one sampling policy")
    if int(n_draws) < 1:
        raise ValueError(f"n_draws must be >= 1, got {n_draws}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    k_count = len(candidates)
    j_draws = np.empty((int(n_draws), k_count))
    for r in range(int(n_draws)):
        store = ReuseStore(features, pool_same_state_action)
        for batch in previous:
            store.add(batch)
        n_prev = store.n_rows
        spans = []
        for k, candidate in enumerate(candidates):
            start = store.n_rows
            store.add(collect(candidate, k, r))
            spans.append(np.arange(start, store.n_rows))
        ev = store.evaluate(policy)
        u = u_hat(store.psi(ev, gamma), ev.log_w)
        kept = np.arange(n_prev)
        for k, span in enumerate(spans):
            rows = np.concatenate([kept, span])
            psi_k = store.psi(ev, gamma, rows)
            j_draws[r, k] = j_criterion(
                u, ls_operator(psi_k, flat_log_weights(ev.log_w[rows], nu), delta)
            )
    j = j_draws.mean(axis=0)
    return JResult(j, j_draws, int(np.argmin(j)))


def epsilon_candidates(
    features: StateActionCopy,
    theta: np.ndarray,
    epsilon: float,
    offsets: Sequence[float] = EPSILON_OFFSETS,
) -> list[EpsilonGreedyPolicy]:
    """Epsilon-greedy versions of the greedy policy of ``theta`` with ``epsilon + offset``
    (capped at 1: uniform actions)."""
    return [
        EpsilonGreedyPolicy(features, theta, epsilon=min(1.0, epsilon + off)) for off in offsets
    ]


@dataclass
class ActivePIResult:
    """What :func:`active_policy_iteration` did, one entry per round.

    ``srpi`` holds the learned policies (``srpi.policies[l-1]`` is ``pi_{l+1}``);
    ``chosen[l-1]`` is the index of round ``l``'s sampling policy among its candidates,
    ``sampling_epsilon[l-1]`` its epsilon, ``j[l-1]`` every candidate's ``J`` (``None`` for
    passive learning).
    """

    srpi: SRPIResult
    chosen: list[int] = field(default_factory=list)
    sampling_epsilon: list[float] = field(default_factory=list)
    j: list[np.ndarray | None] = field(default_factory=list)


def active_policy_iteration(
    features: StateActionCopy,
    gamma: float,
    collect: Callable[[DiscretePolicy, int], Episodes],
    schedule: Sequence[int],
    *,
    active: bool = True,
    epsilon: float = 0.15,
    offsets: Sequence[float] = EPSILON_OFFSETS,
    n_draws: int = 5,
    delta: float = BOOK_DELTA,
    nus: Sequence[float] = NU_GRID,
    n_folds: int = 5,
    initial_theta: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
    progress: Callable[[int, int], None] | None = None,
    pool_same_state_action: bool = True,
) -> ActivePIResult:
    """Active (``active=True``) or passive policy iteration with sample reuse (§5.2).

    Round ``l = 1 .. len(schedule)`` collects ``schedule[l-1]`` episodes with
    ``collect(sampling_policy, n)`` (which must fill ``logp_behavior``). The evaluation
    policy of round ``l`` is epsilon-greedy with ``epsilon / l``; round 1's is greedy in
    ``initial_theta`` (default all ones: ``Q-hat_0 = sum_b phi_b``). Active rounds first
    draw ``n_draws`` reward-free sets of ``schedule[l-1]`` episodes per candidate of
    :func:`epsilon_candidates` and sample with the least ``J``; passive rounds sample with
    the evaluation policy. Evaluation is SRPI's: AIW at the ``nu`` of ``n_folds``-fold IWCV
    over ``nus``, on every episode so far; improvement epsilon-greedy.
    ``progress(round, n_rounds)`` is called after each round.
    """
    schedule = [int(n) for n in schedule]
    if not schedule or min(schedule) < 1:
        raise ValueError(
            f"schedule must be a non-empty list of episode counts >= 1, got {schedule}"
        )
    if not 0.0 < epsilon <= 1.0:
        raise ValueError(f"epsilon must be in (0, 1], got {epsilon}")
    theta0 = np.ones(features.n_features) if initial_theta is None else initial_theta
    kept: list[Episodes] = []
    log = ActivePIResult(srpi=None)  # type: ignore[arg-type]

    def collect_round(policy: EpsilonGreedyPolicy, iteration: int) -> Episodes:
        n = schedule[iteration - 1]
        if active:
            candidates = epsilon_candidates(features, policy.params, policy.epsilon, offsets)
            result = estimate_j(
                features,
                policy,
                candidates,
                lambda cand, k, r: collect(cand, n),
                gamma,
                n_draws,
                kept,
                delta,
                pool_same_state_action=pool_same_state_action,
            )
            sampler, chosen, j = candidates[result.best], result.best, result.j
        else:
            sampler, chosen, j = policy, 0, None
        batch = collect(sampler, n)
        kept.append(batch)
        log.chosen.append(chosen)
        log.sampling_epsilon.append(float(sampler.epsilon))
        log.j.append(j)
        if progress is not None:
            progress(iteration, len(schedule))
        return batch

    log.srpi = srpi(
        features,
        gamma,
        collect_round,
        len(schedule),
        nu="iwcv",
        nus=nus,
        n_folds=n_folds,
        rule="epsilon",
        epsilon=lambda it: epsilon / (it + 1),
        initial_policy=EpsilonGreedyPolicy(features, theta0, epsilon=epsilon),
        rng=rng,
        pool_same_state_action=pool_same_state_action,
    )
    return log
