"""The policy-iteration loop of LSPI and LAPI (book §2.2, Fig. 1.13; §6.2).

:func:`policy_iteration` alternates a policy evaluation of :mod:`statrl_drake.value.lspi`
(least squares, or a loss of :mod:`statrl_drake.value.robust`), optionally with the
cross-validated choice of :mod:`statrl_drake.value.model_selection`, and a policy
improvement; :func:`lapi` is the loop with the absolute loss. Both are importable from
:mod:`statrl_drake.value`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from statrl_drake.data import Episodes
from statrl_drake.features.base import StateActionCopy
from statrl_drake.policies import DiscretePolicy, GibbsPolicy
from statrl_drake.value.lspi import FixedBatch, LSPIFit, fit_q, improve, solve_q
from statrl_drake.value.model_selection import CrossValidation, cross_validate
from statrl_drake.value.robust import check_loss

__all__ = ["PolicyIterationResult", "lapi", "policy_iteration"]


@dataclass
class PolicyIterationResult:
    """What :func:`policy_iteration` learned, with one history entry per iteration."""

    theta: np.ndarray
    policy: DiscretePolicy
    converged: bool
    n_iterations: int
    thetas: list[np.ndarray] = field(default_factory=list)
    fits: list[LSPIFit] = field(default_factory=list)
    returns: list[float] = field(default_factory=list)
    selected: list[tuple[float, float]] = field(default_factory=list)
    evaluated: list[DiscretePolicy] = field(default_factory=list)
    """The policy each entry of ``fits`` evaluated (``fits[l]`` estimates its Q)."""
    episodes: Episodes | None = None


def _same_on_data(old: DiscretePolicy, new: DiscretePolicy, data: Episodes) -> bool:
    next_states = data.states[:, 1:].reshape(-1, data.state_dim)
    return bool(np.array_equal(old.probabilities(next_states), new.probabilities(next_states)))


def _param_value(value: float | Callable[[int], float], iteration: int) -> float:
    return float(value(iteration) if callable(value) else value)


def policy_iteration(
    features: StateActionCopy,
    gamma: float,
    *,
    episodes: Episodes | None = None,
    collect: Callable[[DiscretePolicy, int], Episodes] | None = None,
    initial_policy: DiscretePolicy | None = None,
    rule: str = "greedy",
    epsilon: float | Callable[[int], float] = 0.1,
    tau: float | Callable[[int], float] = 1.0,
    estimator: str = "bellman_residual",
    regularizer: str = "none",
    lam: float = 0.0,
    max_iterations: int = 20,
    tol: float = 1e-6,
    reuse_samples: bool = False,
    pool_same_state_action: bool = True,
    cv: CrossValidation | None = None,
    loss: str = "squared",
    loss_params: dict | None = None,
) -> PolicyIterationResult:
    """LSPI: alternate least-squares evaluation and improvement (Fig. 1.13, §2.2).

    Give either ``episodes`` (offline LSPI: the same samples evaluate every policy, as in
    Lagoudakis & Parr) or ``collect(policy, iteration) -> Episodes`` (on-policy: new samples
    from the current policy each round, as in the book's experiments; ``reuse_samples``
    keeps all rounds' samples — without importance weights, see ch. 4 for the correction).

    Iteration ``l = 1, 2, ...`` evaluates the current policy and improves it with ``rule``;
    ``epsilon`` and ``tau`` may be callables of ``l`` (the book uses ``tau = l`` in §4.5).
    Stops after ``max_iterations`` or when ``||theta_l - theta_{l-1}|| <= tol (1 +
    ||theta_{l-1}||)``. ``initial_policy`` defaults to uniformly random actions
    (a Gibbs policy with theta = 0).

    With ``cv`` (a :class:`~statrl_drake.value.model_selection.CrossValidation`), every
    evaluation first chooses the kernel width and ``lam`` by K-fold CV (§2.2.4) on that
    round's samples (the same folds every round); the choices are in ``result.selected``.

    ``loss`` and ``loss_params`` choose the evaluation's loss (ch. 6): ``loss="absolute"`` is
    LAPI (§6.2); see :mod:`statrl_drake.value.robust`.

    Offline, iteration also stops when the improved policy assigns the same action
    probabilities as the evaluated one at every sampled next state (then the next
    evaluation would reproduce the last one exactly).
    """
    if (episodes is None) == (collect is None):
        raise ValueError("give exactly one of episodes (offline) or collect (on-policy)")
    if max_iterations < 1:
        raise ValueError(f"max_iterations must be >= 1, got {max_iterations}")
    if loss != "squared":
        check_loss(loss, loss_params)
        if cv is not None:
            raise ValueError("cv selects lam for the squared loss only; give cv=None")
    policy = initial_policy or GibbsPolicy(features, np.zeros(features.n_features), tau=1.0)
    result = PolicyIterationResult(np.zeros(features.n_features), policy, False, 0)
    pool: list[Episodes] = []
    previous = None
    # Offline with fixed features, everything about the batch but the policy is computed
    # once: transitions, state features, phi(s, a) and the psi-hat groups.
    fixed = (
        FixedBatch(episodes, features, pool_same_state_action)
        if (collect is None and cv is None)
        else None
    )
    probs = None  # pi(a' | s') of the policy to evaluate next, at the batch's next states
    for iteration in range(1, max_iterations + 1):
        if collect is not None:
            batch = collect(policy, iteration)
            pool = [*pool, batch] if reuse_samples else [batch]
            data = Episodes.concatenate(pool) if len(pool) > 1 else batch
            result.returns.append(float(np.mean(batch.returns(gamma))))
        else:
            data = episodes
        lam_used = lam
        if cv is not None:
            choice = cross_validate(
                data,
                cv.feature_factory,
                policy,
                gamma,
                cv.sigmas,
                cv.lams,
                estimator,
                regularizer,
                cv.n_folds,
                rng=np.random.default_rng(cv.seed),
            )
            features, lam_used = cv.feature_factory(choice.best_sigma), choice.best_lam
            result.selected.append((choice.best_sigma, choice.best_lam))
        if fixed is not None:
            if probs is None:
                probs = fixed.next_probabilities(policy)
            design = fixed.design(policy, gamma, probs=probs, reuse=True)
            fit = solve_q(design, estimator, regularizer, lam_used, loss=loss,
                          loss_params=loss_params)  # fmt: skip
        else:
            fit = fit_q(
                data,
                features,
                policy,
                gamma,
                estimator,
                regularizer,
                lam_used,
                pool_same_state_action,
                loss=loss,
                loss_params=loss_params,
            )
        result.evaluated.append(policy)
        policy = improve(
            features,
            fit.theta,
            rule,
            epsilon=_param_value(epsilon, iteration),
            tau=_param_value(tau, iteration),
        )
        result.thetas.append(fit.theta)
        result.fits.append(fit)
        result.theta, result.policy, result.n_iterations = fit.theta, policy, iteration
        result.episodes = data
        if (
            previous is not None
            and previous.shape == fit.theta.shape
            and np.linalg.norm(fit.theta - previous) <= tol * (1.0 + np.linalg.norm(previous))
        ):
            result.converged = True
            break
        previous = fit.theta
        if fixed is not None:
            evaluated_probs, probs = probs, fixed.next_probabilities(policy)
            same = np.array_equal(evaluated_probs, probs)
        else:
            same = collect is None and _same_on_data(result.evaluated[-1], policy, data)
        if same:
            # Offline, the evaluation sees the policy only through pi(.|s') at the sampled
            # next states: if that is unchanged, the next fit would repeat this one exactly.
            result.converged = True
            break
    return result


def lapi(
    features,
    gamma: float,
    *,
    collect: Callable | None = None,
    episodes=None,
    loss: str = "absolute",
    loss_params: Mapping[str, float] | None = None,
    **kwargs,
):
    """Least-absolute policy iteration (§6.2): :func:`~statrl_drake.value.policy_iteration`
    with the absolute-loss evaluation (or another loss of this module).

    Everything else — data collection, improvement rules, stopping — is LSPI's; keyword
    arguments pass through (e.g. ``rule="gibbs", tau=lambda l: 10 - l + 1`` for the acrobot).
    """
    return policy_iteration(
        features,
        gamma,
        collect=collect,
        episodes=episodes,
        loss=loss,
        loss_params=loss_params,
        **kwargs,
    )
