"""A fitted transition model as an environment: artificial trajectories (§10.2 step 3).

:class:`ModelEnv` gives a model ``p-hat(s'|s, a)`` the ``rollout`` of the batched numpy
envs; M-PGPE (:func:`statrl_drake.model_based.m_pgpe`), the planners and the Drake
stochastic plant (:class:`statrl_drake.drake.model_plant.ModelPlant`) all roll through it.
It needs only the model's ``sample``: no learner, no physics engine.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from statrl_drake.rollout import BatchedEnv

__all__ = ["ModelEnv", "check_box", "clip_box"]


def _bound(name: str, value) -> np.ndarray | None:
    if value is None:
        return None
    b = np.atleast_1d(np.asarray(value, dtype=float))
    if b.ndim != 1 or np.any(np.isnan(b)):
        raise ValueError(f"{name} must be a number or a 1-D array without NaN, got {value!r}")
    return b


def check_box(low_name, low, high_name, high):
    low, high = _bound(low_name, low), _bound(high_name, high)
    if low is not None and high is not None:
        if low.shape != high.shape and low.size != 1 and high.size != 1:
            raise ValueError(
                f"{low_name} has shape {low.shape} and {high_name} {high.shape}; expected equal"
            )
        if np.any(low > high):
            raise ValueError(f"{low_name} must be <= {high_name}, got {low} and {high}")
    return low, high


def clip_box(x: np.ndarray, low, high) -> np.ndarray:
    if low is None and high is None:
        return x
    return np.clip(x, low, high)


class ModelEnv(BatchedEnv):
    """A fitted transition model as an environment: artificial trajectories (§10.2 step 3).

    ``rollout`` has the signature and conventions of the batched numpy envs
    (:meth:`statrl_drake.envs.toy.LinearToyTask.rollout`) and runs all episodes at once: at
    each step the whole batch of ``(s_t, a_t)`` goes through one ``model.sample`` call.

    Parameters
    ----------
    model
        A fitted model with ``sample(X (n, ds + da), rng) -> (n, ds)``.
    reward_fn
        ``reward_fn(states (n, ds), actions (n, da), next_states (n, ds)) -> (n,)``: the
        known reward ``r(s, a, s')`` (the book learns only the transition model), the
        ``reward`` method of every env.
    initial_sampler
        ``initial_sampler(n, rng) -> (n, ds)``: the start-state distribution.
    action_low, action_high
        Optional action box: the policy's action is clipped into it before it acts (and
        is recorded clipped), as the real task does.
    state_low, state_high
        Optional state box: sampled next states are projected onto it, so a model whose
        density leaks out of the box still gives states the task can be in.
    project
        Optional ``project(next_states (n, ds)) -> (n, ds)`` applied after the box, e.g.
        wrapping angles back into their range (:meth:`DrakeEnv.model_env
        <statrl_drake.drake.env.DrakeEnv.model_env>`).

    Random draws, in this order, all from the ``rng`` passed to :meth:`rollout`: the start
    states, the policy parameters, then per step the actions (stochastic policies only)
    and one ``model.sample`` of the whole batch. The same seed gives the same artificial
    rollouts.
    """

    def __init__(
        self,
        model,
        reward_fn: Callable[..., np.ndarray],
        initial_sampler: Callable[[int, np.random.Generator], np.ndarray],
        action_low=None,
        action_high=None,
        state_low=None,
        state_high=None,
        project: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        if not callable(getattr(model, "sample", None)):
            raise TypeError(f"model must have a sample(X, rng) method, got {type(model).__name__}")
        if not callable(reward_fn):
            raise TypeError("reward_fn must be callable")
        if not callable(initial_sampler):
            raise TypeError("initial_sampler must be callable as initial_sampler(n, rng)")
        self.model = model
        self.reward_fn = reward_fn
        self.initial_sampler = initial_sampler
        self.action_low, self.action_high = check_box(
            "action_low", action_low, "action_high", action_high
        )
        self.state_low, self.state_high = check_box(
            "state_low", state_low, "state_high", state_high
        )
        if project is not None and not callable(project):
            raise TypeError("project must be callable as project(next_states)")
        self.project = project

    # ------------------------------------------------------------ one step
    def clip_actions(self, actions: np.ndarray) -> np.ndarray:
        return clip_box(np.asarray(actions, dtype=float), self.action_low, self.action_high)

    def step(self, states: np.ndarray, actions: np.ndarray, rng: np.random.Generator):
        """``s' ~ p-hat(. | s, clip(a))`` for a batch ``(M, ds)``, ``(M, da)``: one
        ``model.sample`` call, then the state box. The step :class:`ModelPlant` also takes."""
        s = np.asarray(states, dtype=float)
        a = self.clip_actions(actions)
        if s.ndim != 2 or a.ndim != 2 or a.shape[0] != s.shape[0]:
            raise ValueError(f"states {s.shape} and actions {a.shape} must be (M, ds) and (M, da)")
        nxt = np.asarray(self.model.sample(np.concatenate([s, a], axis=1), rng), dtype=float)
        if nxt.ndim == 1 and s.shape[1] == 1 and nxt.size == s.shape[0]:
            nxt = nxt[:, None]
        if nxt.shape != s.shape:
            raise ValueError(
                f"model.sample returned shape {nxt.shape}, expected {s.shape} (one s' per row)"
            )
        if not np.all(np.isfinite(nxt)):
            raise ValueError("model.sample returned NaN or inf next states")
        nxt = clip_box(nxt, self.state_low, self.state_high)
        return nxt if self.project is None else np.asarray(self.project(nxt), dtype=float)

    def reward(self, states, actions, next_states) -> np.ndarray:
        """``(n,)`` rewards ``r(s, a, s')`` of a batch of transitions."""
        r = np.asarray(self.reward_fn(states, actions, next_states), dtype=float).reshape(-1)
        if r.shape[0] != np.shape(states)[0]:
            raise ValueError(
                f"reward_fn returned {r.shape[0]} rewards for {np.shape(states)[0]} transitions"
            )
        return r

    def episode_rewards(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``(N, T)`` rewards of logged ``states (N, T+1, ds)`` and ``actions (N, T, da)``,
        one vectorised :meth:`reward` call on all transitions."""
        n, t, ds = states.shape[0], states.shape[1] - 1, states.shape[2]
        flat = self.reward(
            states[:, :-1].reshape(-1, ds),
            actions.reshape(n * t, -1),
            states[:, 1:].reshape(-1, ds),
        )
        return flat.reshape(n, t)

    def start_states(
        self, n: int, rng: np.random.Generator, initial_states: np.ndarray | None = None
    ) -> np.ndarray:
        """``(n, ds)`` start states: ``initial_states`` checked, or ``initial_sampler(n, rng)``
        (the first draw of a rollout)."""
        raw = self.initial_sampler(n, rng) if initial_states is None else initial_states
        s0 = np.asarray(raw, dtype=float)
        if s0.ndim == 1:
            s0 = s0[:, None]
        if s0.ndim != 2 or s0.shape[0] != n:
            raise ValueError(f"initial_states has shape {np.shape(raw)}, expected ({n}, ds)")
        if not np.all(np.isfinite(s0)):
            raise ValueError("initial_states contains NaN or inf")
        return s0

    # ---------------------------------------------------------------- rollout
    @classmethod
    def like(cls, real_env, model) -> ModelEnv:
        """A ModelEnv for ``model`` with the reward, start states and boxes of ``real_env``.

        ``real_env.model_env(model)`` if the env has one (every Drake task does); else an env
        with ``reward(s, a, s')`` and ``sample_initial_states(n, rng)``, whose
        ``action_low``/``action_high``/``state_low``/``state_high`` are used if present.
        """
        if callable(getattr(real_env, "model_env", None)):
            return real_env.model_env(model)
        for name in ("reward", "sample_initial_states"):
            if not callable(getattr(real_env, name, None)):
                raise TypeError(f"real_env must have a {name} method to build a ModelEnv")
        return cls(
            model,
            real_env.reward,
            real_env.sample_initial_states,
            *(
                getattr(real_env, k, None)
                for k in ("action_low", "action_high", "state_low", "state_high")
            ),
        )
