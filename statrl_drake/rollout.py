"""The batched numpy rollout loop shared by the continuous numpy tasks and ``ModelEnv``, and the
one sampler protocol every rollout takes.

Every such task advances all ``N`` episodes together with a Python loop over time only: one
policy call and one dynamics call per step for the whole batch. What differs between tasks
(dynamics, reward, action clipping) is passed in; the loop, the per-episode parameters of
PGPE (§9.1) and the behaviour log-densities are handled here once.

**Samplers.** Per-episode policy parameters (``param_sampler``) and, in the Drake envs,
start states (``initial_state_sampler``) come from an object with one method,
``sample(n, rng) -> (n, B)`` (:class:`Sampler`), e.g.
:class:`~statrl_drake.policies.GaussianPrior`. A batched numpy env asks for all ``N`` rows
at once with its generator; a Drake env asks for one row per episode,
``sample(1, episode_rng)[0]``, with that episode's own generator (so a process pool gives
the serial result). A function drawing one vector, ``fn(rng) -> (B,)``, becomes a sampler
with :class:`FunctionSampler`; a fixed list of vectors (one per episode, in order) with
:class:`FixedSamples`. Start states given outright are an ``initial_states`` array of one
row per episode in every env.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

from statrl_drake.data import Episodes

__all__ = [
    "BatchedEnv",
    "CheckedRollout",
    "Env",
    "FixedSamples",
    "FunctionSampler",
    "Sampler",
    "SamplerError",
    "check_count",
    "check_rng",
    "check_sampler",
    "draw_one",
    "episode_params",
    "draw_params",
    "rollout_batched",
    "start_states_1d",
]


class Env(Protocol):
    """The one environment protocol, numpy and Drake tasks alike.

    ``rollout(policy, n_episodes, horizon, rng, *, initial_states=None, param_sampler=None)
    -> Episodes`` runs ``n_episodes`` episodes of ``horizon`` steps (``initial_states``: one
    start state per episode given outright; ``param_sampler``: a :class:`Sampler` of one
    policy parameter vector per episode, for policies with ``sample_with_params``), and
    ``sample_initial_states(n, rng) -> (n, ds)`` draws start states (in observation space).
    Tasks for model-based learning also have the reward ``reward(s, a, s')`` and, for
    Drake tasks, ``model_env(model)``. A Drake env's ``initial_states`` are plant states
    ``[q; v]`` (an observation need not determine the plant's state).
    """

    def rollout(
        self, policy, n_episodes: int, horizon: int, rng: np.random.Generator, *,
        initial_states=None, param_sampler=None,
    ) -> Episodes: ...  # fmt: skip

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray: ...


@runtime_checkable
class Sampler(Protocol):
    """The one sampler protocol: ``sample(n, rng) -> (n, B)``, ``n`` rows drawn with ``rng``."""

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray: ...


class FunctionSampler:
    """A :class:`Sampler` from a function drawing one vector, ``fn(rng) -> (B,)``.

    ``sample(n, rng)`` stacks ``n`` calls of ``fn(rng)``, in order, so a Drake env's
    ``sample(1, episode_rng)`` is exactly one call of ``fn`` with the episode's generator.
    """

    def __init__(self, fn: Callable[[np.random.Generator], np.ndarray]) -> None:
        if not callable(fn):
            raise TypeError(f"FunctionSampler needs a function fn(rng), got {fn!r}")
        self.fn = fn

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.array([np.asarray(self.fn(rng), dtype=float).reshape(-1) for _ in range(n)])

    def __repr__(self) -> str:
        return f"FunctionSampler({self.fn!r})"


class FixedSamples:
    """A :class:`Sampler` handing out the rows of ``rows (M, B)`` in order, ignoring ``rng``.

    Each ``sample(n, rng)`` returns the next ``n`` rows, so a rollout of ``M`` episodes gets
    row ``k`` for episode ``k`` whether the env asks for all rows at once (numpy) or one per
    episode (Drake). Asking for more rows than are left raises ``RuntimeError``.
    """

    def __init__(self, rows) -> None:
        rows = np.asarray(rows, dtype=float)
        if rows.ndim != 2 or rows.shape[0] == 0:
            raise ValueError(f"rows must be a non-empty (M, B) array, got shape {rows.shape}")
        self.rows = rows
        self.position = 0

    def sample(self, n: int, rng: np.random.Generator | None = None) -> np.ndarray:
        out = self.rows[self.position : self.position + int(n)]
        if out.shape[0] != n:
            raise RuntimeError(
                f"asked for {n} rows with {self.rows.shape[0] - self.position} of "
                f"{self.rows.shape[0]} left"
            )
        self.position += int(n)
        return out.copy()


class SamplerError(ValueError):
    """A sampler (``param_sampler``, ``initial_state_sampler``) gave rows a rollout cannot
    use: of the wrong shape, or not finite. Also a ``ValueError``."""


def check_sampler(name: str, sampler) -> None:
    """``TypeError`` unless ``sampler`` follows the :class:`Sampler` protocol."""
    if not callable(getattr(sampler, "sample", None)):
        hint = "; wrap a function fn(rng) as FunctionSampler(fn)" if callable(sampler) else ""
        raise TypeError(
            f"{name} must have a sample(n, rng) -> (n, B) method (statrl_drake.rollout."
            f"Sampler), got {type(sampler).__name__}{hint}"
        )


def check_rng(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"rng must be a numpy Generator (np.random.default_rng(seed)), got {type(rng).__name__}"
        )
    return rng


def check_count(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def start_states_1d(initial_states, n: int, sample) -> np.ndarray:
    """``(n, 1)`` start states of a 1-D task: ``sample(n)`` if ``initial_states`` is None,
    else ``initial_states`` of shape ``(n,)`` or ``(n, 1)``, checked."""
    if initial_states is None:
        return sample(n)
    s0 = np.asarray(initial_states, dtype=float)
    if s0.ndim > 2 or s0.size != n or (s0.ndim == 2 and s0.shape[1] != 1):
        raise ValueError(
            f"initial_states has shape {np.shape(initial_states)}, expected ({n},) or ({n}, 1) "
            f"for n_episodes={n}"
        )
    s0 = s0.reshape(n, 1)
    if not np.all(np.isfinite(s0)):
        raise ValueError("initial_states contains NaN or inf")
    return s0


class CheckedRollout:
    """The Env protocol's ``rollout`` written once: it checks the Generator, the number of
    episodes and the horizon (``None``: :attr:`default_horizon`), then hands them to the
    task's :meth:`run_episodes`."""

    default_horizon: int | None = None

    def rollout(
        self,
        policy,
        n_episodes: int,
        horizon: int | None,
        rng: np.random.Generator,
        *,
        initial_states: np.ndarray | None = None,
        param_sampler: Sampler | None = None,
    ) -> Episodes:
        """Run ``n_episodes`` episodes of ``horizon`` steps (:meth:`run_episodes`).

        Parameters
        ----------
        policy
            Without ``param_sampler``: any object with ``sample(states (N, ds), rng) ->
            (N, da)``; if it is stochastic with a ``log_prob``, ``logp_behavior`` holds
            ``log pi(a_t | s_t)`` of every action it proposed (before clipping). With
            ``param_sampler``: a policy with ``sample_with_params(states, params)`` (e.g.
            :class:`~statrl_drake.policies.DeterministicLinearPolicy`).
        n_episodes, horizon
            ``N >= 1`` and ``T >= 1`` (``horizon=None``: the task's ``default_horizon``).
        rng
            Draws everything random: for the batched numpy tasks, in this order, the start
            states, the per-episode parameters, then per step the actions (stochastic
            policies) and the dynamics' randomness; a task that draws per episode says so.
        initial_states
            Optional start states instead of the task's distribution (for a 1-D task
            ``(N,)`` or ``(N, 1)``, else ``(N, ds)``; a Drake task's are plant states).
        param_sampler
            A :class:`Sampler`, ``sample(n, rng) -> (n, B)`` (e.g. a
            :class:`~statrl_drake.policies.GaussianPrior`; the batched tasks ask it once for
            all episodes): each episode runs its own parameter vector, drawn at its start
            (§9.1), stored in ``Episodes.policy_params``;
            ``logp_behavior`` is then ``None`` (the density importance weighting needs is
            the prior's, not the policy's).

        Returns
        -------
        Episodes
        """
        check_rng(rng)
        n = check_count("n_episodes", n_episodes)
        t_max = check_count("horizon", self.default_horizon if horizon is None else horizon)
        return self.run_episodes(
            policy, n, t_max, rng, initial_states=initial_states, param_sampler=param_sampler
        )

    def run_episodes(
        self, policy, n_episodes: int, horizon: int, rng: np.random.Generator, *,
        initial_states, param_sampler,
    ) -> Episodes:  # fmt: skip
        """The :class:`~statrl_drake.data.Episodes` of :meth:`rollout`'s checked arguments."""
        raise NotImplementedError


class BatchedEnv(CheckedRollout):
    """Base of the numpy tasks whose episodes all advance together through
    :func:`rollout_batched` (the toy, LQ and continuous chain tasks, :class:`ModelEnv`).

    A subclass supplies ``step(states, actions, rng)``, ``sample_initial_states(n, rng)`` and
    ``episode_rewards(states (N, T+1, ds), actions (N, T, da)) -> (N, T)``; optionally
    ``clip_actions(actions)`` (the applied action, recorded in ``Episodes.actions``),
    ``start_states`` (default: a 1-D task's, :func:`start_states_1d`) and
    ``default_horizon`` (the horizon of ``rollout(..., horizon=None)``).
    """

    clip_actions: Callable[[np.ndarray], np.ndarray] | None = None

    def start_states(
        self, n: int, rng: np.random.Generator, initial_states: np.ndarray | None = None
    ) -> np.ndarray:
        """``(n, 1)`` start states: ``initial_states`` checked, or drawn."""
        return start_states_1d(initial_states, n, lambda k: self.sample_initial_states(k, rng))

    def run_episodes(
        self, policy, n_episodes, horizon, rng, *, initial_states, param_sampler
    ) -> Episodes:
        """All episodes at once (a loop over time only): the start states (``initial_states``
        checked, or drawn), then :meth:`run_batch`."""
        s0 = self.start_states(n_episodes, rng, initial_states)
        return self.run_batch(policy, s0, horizon, rng, param_sampler)

    def run_batch(
        self, policy, s0: np.ndarray, horizon: int, rng: np.random.Generator, param_sampler
    ) -> Episodes:
        """The episodes of :meth:`rollout` from its checked start states ``s0 (N, ds)``:
        :func:`rollout_batched` with the task's ``step``, ``episode_rewards`` and
        ``clip_actions`` (a task whose batch is simulated elsewhere overrides this)."""
        return rollout_batched(
            policy,
            s0,
            horizon,
            rng,
            self.step,
            self.episode_rewards,
            param_sampler=param_sampler,
            clip=self.clip_actions,
        )


def draw_params(param_sampler, n: int, rng: np.random.Generator, name: str = "param_sampler"):
    """``(n, B)`` finite rows ``param_sampler.sample(n, rng)``, checked
    (:class:`SamplerError` otherwise)."""
    check_sampler(name, param_sampler)
    drawn = param_sampler.sample(n, rng)
    try:
        thetas = np.asarray(drawn, dtype=float)
    except (TypeError, ValueError) as err:
        raise SamplerError(f"{name} gave rows that are not numbers: {err}") from err
    if thetas.ndim == 1 and n == 1:
        thetas = thetas[None, :]
    if thetas.ndim != 2 or thetas.shape[0] != n:
        raise SamplerError(f"{name} gave rows of shape {thetas.shape}, expected ({n}, B)")
    if not np.all(np.isfinite(thetas)):
        raise SamplerError(f"{name} gave NaN or inf values")
    return thetas


def episode_params(policy, param_sampler, n: int, rng: np.random.Generator):
    """``(n, B)`` per-episode parameters drawn from ``param_sampler`` for a batched rollout
    (``None`` without a sampler); the policy must act with them, ``sample_with_params``."""
    if param_sampler is None:
        return None
    if not callable(getattr(policy, "sample_with_params", None)):
        raise TypeError(
            f"param_sampler needs a policy with sample_with_params, got {type(policy).__name__}"
        )
    return draw_params(param_sampler, n, rng)


def draw_one(sampler, rng: np.random.Generator, name: str = "param_sampler") -> np.ndarray:
    """One row ``sampler.sample(1, rng)[0]``: what a Drake env draws per episode."""
    return draw_params(sampler, 1, rng, name)[0]


def rollout_batched(
    policy,
    s0: np.ndarray,
    horizon: int,
    rng: np.random.Generator,
    step: Callable[[np.ndarray, np.ndarray, np.random.Generator], np.ndarray],
    rewards: Callable[[np.ndarray, np.ndarray], np.ndarray],
    *,
    param_sampler=None,
    clip: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Episodes:
    """Roll ``len(s0)`` episodes of ``horizon`` steps from the start states ``s0 (N, ds)``.

    Draw order: the per-episode parameters (if ``param_sampler``), then per step the
    actions and the dynamics' randomness. ``logp_behavior`` is the policy's density of the
    action it proposed (before ``clip``), filled for stochastic policies without
    per-episode parameters; ``actions`` holds the applied (clipped) action, and ``step``
    receives it. ``rewards(states (N, T+1, ds), actions (N, T, da)) -> (N, T)`` is computed
    once after the loop.
    """
    n = s0.shape[0]
    thetas = episode_params(policy, param_sampler, n, rng)
    log_prob = getattr(policy, "log_prob", None)
    if thetas is not None or not getattr(policy, "stochastic", True):
        log_prob = None
    states = np.empty((n, horizon + 1, s0.shape[1]))
    states[:, 0] = s0
    actions = None
    logp = np.empty((n, horizon)) if log_prob is not None else None
    for t in range(horizon):
        s = states[:, t]
        if thetas is None:
            a = np.asarray(policy.sample(s, rng), dtype=float)
        else:
            a = np.asarray(policy.sample_with_params(s, thetas), dtype=float)
        if a.ndim == 1 and a.size == n:
            a = a[:, None]
        if a.ndim != 2 or a.shape[0] != n:
            raise ValueError(f"the policy returned actions of shape {a.shape}, expected ({n}, da)")
        if actions is None:
            actions = np.empty((n, horizon, a.shape[1]))
        if logp is not None:
            try:
                logp[:, t] = log_prob(s, a)
            except NotImplementedError:
                logp = None
        actions[:, t] = a if clip is None else clip(a)
        states[:, t + 1] = step(s, actions[:, t], rng)
    return Episodes(
        states, actions, rewards(states, actions), logp_behavior=logp, policy_params=thetas
    )
