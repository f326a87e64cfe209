"""What a planner simulates: open-loop returns of action sequences on a batched model.

A planner scores candidate action sequences by simulating them. Everything it needs from a
model is :meth:`OpenLoopModel.returns`: ``M`` start states and ``M`` action sequences of
``H`` steps in, ``M`` discounted returns out, one sampled trajectory each. Three models:

- :class:`ModelEnvReturns`: any :class:`~statrl_drake.model_based.ModelEnv` (a fitted LSCDE
  or GP, or a task's exact law such as
  :meth:`~statrl_drake.envs.continuous_chain.ContinuousChainWalk.true_model`), stepped in
  numpy, the whole batch per ``model.sample`` call.
- :class:`DrakePlantReturns`: the same ``ModelEnv`` as the stochastic Drake plant
  :class:`~statrl_drake.drake.model_plant.ModelPlant`, driven by the action sequences in
  a Drake Simulator. It draws the same numbers in the same order as
  :class:`ModelEnvReturns`, so both give the same returns for the same Generator.
- :class:`DrakeStepModel`: a task's own Drake plant (its MultibodyPlant, PD actuation and
  actuator noise) behind the transition-model interface ``sample(X, rng)``, one control
  period per row; with the task's ``model_env`` it is the exact model of the oracle planner.
"""

from __future__ import annotations

import functools
from typing import Protocol

import numpy as np

from statrl_drake.envs.model import ModelEnv

__all__ = [
    "BoxClip",
    "DrakePlantReturns",
    "DrakeStepModel",
    "ModelEnvReturns",
    "OpenLoopModel",
    "Tiled",
    "as_open_loop",
]


class OpenLoopModel(Protocol):
    """The interface the planners use."""

    action_low: np.ndarray | None
    action_high: np.ndarray | None

    def returns(
        self, states: np.ndarray, actions: np.ndarray, gamma: float, rng: np.random.Generator
    ) -> np.ndarray:
        """``(M,)`` discounted returns ``sum_t gamma^t r_t`` of ``actions (M, H, da)`` from
        ``states (M, ds)``, one sampled trajectory per row."""


def _check_batch(states, actions) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(states, dtype=float)
    a = np.asarray(actions, dtype=float)
    if s.ndim != 2 or a.ndim != 3 or a.shape[0] != s.shape[0] or a.shape[1] < 1:
        raise ValueError(
            f"states {s.shape} and actions {a.shape} must be (M, ds) and (M, H, da), H >= 1"
        )
    if not (np.isfinite(s).all() and np.isfinite(a).all()):
        raise ValueError("states and actions must be finite")
    return s, a


class Tiled:
    """A vector ``(d,)`` broadcast to full shapes ``(..., d)``: built once per shape, kept.

    numpy's ufuncs loop over the innermost axis, so an operand of shape ``(d,)`` against
    an array ``(..., d)`` costs one inner loop of ``d`` elements per row: about 10x slower
    than an operand of the array's own shape for ``d = 2``. A planner meets the same few
    shapes at every decision, so the full-shape copies are made once.
    """

    _KEEP = 8
    """Shapes kept; one more distinct shape restarts the cache."""

    def __init__(self, vector) -> None:
        self.vector = np.asarray(vector, dtype=float)
        self._full: dict[tuple[int, ...], np.ndarray] = {}

    def __call__(self, shape: tuple[int, ...]) -> np.ndarray:
        full = self._full.get(shape)
        if full is None:
            if len(self._full) >= self._KEEP:
                self._full.clear()
            full = np.ascontiguousarray(np.broadcast_to(self.vector, shape))
            full.flags.writeable = False
            self._full[shape] = full
        return full


class BoxClip:
    """``np.clip(x, low, high)`` for ``x (..., d)``, with :class:`Tiled` bounds.

    The same numbers as ``np.clip`` with the ``(d,)`` bounds, as ``minimum(maximum(x,
    low), high)`` (``np.clip``'s own wrapper costs more than the two passes here); a bound
    of ``None`` is no bound, and :attr:`active` is false when both are ``None``.
    """

    def __init__(self, low, high) -> None:
        self.low, self.high = low, high
        self.active = low is not None or high is not None
        self._low = Tiled(-np.inf if low is None else low)
        self._high = Tiled(np.inf if high is None else high)

    def __call__(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        out = np.maximum(x, self._low(x.shape), out=out)
        return np.minimum(out, self._high(x.shape), out=out)


def _records(x: np.ndarray) -> np.ndarray:
    """``x (..., d)`` as an array ``(...)`` of records of its last axis (numpy's void dtype).

    Copying records moves one element per row where copying ``x`` runs an inner loop of
    ``d`` elements per row: twice as fast for the actions of a horizon (``d = 2``). The
    last axis must be contiguous.
    """
    return x.view(np.dtype((np.void, x.shape[-1] * x.itemsize)))[..., 0]


@functools.lru_cache(maxsize=16)
def _powers(gamma: float, horizon: int) -> np.ndarray:
    powers = gamma ** np.arange(horizon)
    powers.flags.writeable = False
    return powers


def _discounted(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``(M,)`` returns ``sum_t gamma^t r_t`` of ``rewards (M, H)``."""
    if not np.isfinite(rewards).all():
        raise ValueError("the model's rewards contain NaN or inf")
    return rewards @ _powers(float(gamma), rewards.shape[1])


class ModelEnvReturns:
    """Open-loop returns on a :class:`~statrl_drake.model_based.ModelEnv`, in numpy.

    Per step, :meth:`ModelEnv.step`'s computation on the whole batch: the actions clipped
    into the env's box (once, for the whole horizon), one ``model.sample`` call on the rows
    ``[s, a]``, the shape and finiteness checks, the state box and the env's ``project``;
    then the env's reward of all ``M H`` transitions in one :meth:`ModelEnv.reward` call
    (the reward is a function of each row alone). The numbers are those of stepping with
    :meth:`ModelEnv.step` and one reward call per step (tested).

    The rows ``[s_t, a_t]`` of every step live in one ``(H + 1, M, ds + da)`` buffer kept
    between calls of the same size: ``model.sample`` gets a view of step ``t``'s rows and
    the reward gets views of the whole trajectory, so a step costs the model's draw and
    one copy of its output, and no call allocates (and page-faults in) its working memory
    afresh. The boxes are applied with full-shape bounds (:class:`BoxClip`). Neither the
    model nor the reward may keep references to their inputs past the call.
    """

    def __init__(self, model_env: ModelEnv) -> None:
        if not isinstance(model_env, ModelEnv):
            raise TypeError(f"model_env must be a ModelEnv, got {type(model_env).__name__}")
        self.model_env = model_env
        self.action_low, self.action_high = model_env.action_low, model_env.action_high
        self._action_box = BoxClip(model_env.action_low, model_env.action_high)
        self._state_box = BoxClip(model_env.state_low, model_env.state_high)
        self._rows = np.empty((0, 0, 0))

    def returns(self, states, actions, gamma: float, rng: np.random.Generator) -> np.ndarray:
        s, a = _check_batch(states, actions)
        env = self.model_env
        m, horizon, da = a.shape
        ds = s.shape[1]
        rows = self._buffer((horizon + 1, m, ds + da))
        acts = rows[:-1, :, ds:]
        clipped = self._action_box(a) if self._action_box.active else np.ascontiguousarray(a)
        _records(acts)[...] = _records(clipped).T
        rows[0, :, :ds] = s
        for t in range(horizon):
            rows[t + 1, :, :ds] = self._next_states(env.model.sample(rows[t], rng), (m, ds))
        states, nxt = rows[:-1, :, :ds].reshape(-1, ds), rows[1:, :, :ds].reshape(-1, ds)
        r = env.reward(states, acts.reshape(-1, da), nxt)
        # (M, H) in row order, as one reward call per step gave them
        return _discounted(np.ascontiguousarray(r.reshape(horizon, m).T), gamma)

    def _buffer(self, shape: tuple[int, int, int]) -> np.ndarray:
        if self._rows.shape != shape:
            self._rows = np.empty(shape)
        return self._rows

    def _next_states(self, drawn, shape: tuple[int, int]) -> np.ndarray:
        """What :meth:`ModelEnv.step` makes of ``model.sample``'s output."""
        nxt = np.asarray(drawn, dtype=float)
        if nxt.ndim == 1 and shape[1] == 1 and nxt.size == shape[0]:
            nxt = nxt[:, None]
        if nxt.shape != shape:
            raise ValueError(
                f"model.sample returned shape {nxt.shape}, expected {shape} (one s' per row)"
            )
        if not np.isfinite(nxt).all():
            raise ValueError("model.sample returned NaN or inf next states")
        if self._state_box.active:
            nxt = self._state_box(nxt)
        project = self.model_env.project
        return nxt if project is None else np.asarray(project(nxt), dtype=float)


class DrakePlantReturns:
    """Open-loop returns on the learned model as a stochastic Drake plant.

    One :class:`~statrl_drake.drake.model_plant.ModelPlant` and its Simulator per batch
    size ``M``, built on first use and kept; each call writes the start states, reseeds the
    plant with the caller's Generator, and per step fixes the ``actions`` input and
    advances one period. Rewards are the ModelEnv's, computed from the logged states.
    """

    def __init__(self, model_env: ModelEnv, period: float = 1.0) -> None:
        if not isinstance(model_env, ModelEnv):
            raise TypeError(f"model_env must be a ModelEnv, got {type(model_env).__name__}")
        self.model_env, self.period = model_env, float(period)
        self.action_low, self.action_high = model_env.action_low, model_env.action_high
        self._loops: dict[tuple[int, int, int], tuple] = {}

    def _loop(self, m: int, ds: int, da: int):
        key = (m, ds, da)
        if key not in self._loops:
            from pydrake.systems.analysis import Simulator

            from statrl_drake.drake.model_plant import ModelPlant

            plant = ModelPlant(self.model_env, m, ds, da, self.period)
            self._loops[key] = (plant, Simulator(plant))
        return self._loops[key]

    def returns(self, states, actions, gamma: float, rng: np.random.Generator) -> np.ndarray:
        s, a = _check_batch(states, actions)
        m, horizon, da = a.shape
        plant, simulator = self._loop(m, s.shape[1], da)
        context = simulator.get_mutable_context()
        context.SetTime(0.0)
        plant.set_states(context, s)
        plant.reseed(rng)
        port = plant.get_input_port(0)
        held = context.get_discrete_state(0)
        env, acts = self.model_env, self.model_env.clip_actions(a)
        traj = np.empty((m, horizon + 1, s.shape[1]))
        traj[:, 0] = s
        try:
            simulator.Initialize()
            for t in range(horizon):
                port.FixValue(context, acts[:, t].ravel())
                simulator.AdvanceTo((t + 1) * self.period)
                traj[:, t + 1] = held.get_value().reshape(m, -1)
        finally:
            plant.reseed(0)  # hold no reference to the caller's Generator
        return _discounted(env.episode_rewards(traj, acts), gamma)


def as_open_loop(model) -> OpenLoopModel:
    """``model`` itself if it has ``returns``; a :class:`ModelEnvReturns` of a ModelEnv."""
    if isinstance(model, ModelEnv):
        return ModelEnvReturns(model)
    if callable(getattr(model, "returns", None)):
        return model
    raise TypeError(
        f"model must be a ModelEnv or have returns(states, actions, gamma, rng), got "
        f"{type(model).__name__}"
    )


class DrakeStepModel:
    """A Drake task's own plant as a transition model: ``s' ~ p(. | s, a)`` exactly.

    ``sample(X, rng)`` takes rows ``X = [s, a]`` (observation, target command) and, for
    each row, sets the plant's state to ``s``, adds the task's actuator noise to the clipped
    command (one mixture draw per actuator, as the task's PolicySystem does), clips into the
    box again, and simulates one control period with the task's own diagram (plant and PD
    actuation). The observation must be the whole plant state, unscaled and unwrapped (the
    2-joint humanoid: ``(q, qdot)`` of its two joints). ``fit`` does nothing.

    One Python-driven simulation per row, so it is the slow, exact reference (the oracle),
    not a model for large populations.
    """

    def __init__(self, env) -> None:
        from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
        from pydrake.systems.framework import DiagramBuilder

        from statrl_drake.drake.diagram import COMMAND_INPUT, add_task

        obs = env.observer
        nx = len(env.plant_state_names)
        if not (
            obs.size == nx
            and np.array_equal(obs.index, np.arange(nx))
            and np.allclose(obs.scale, 1.0)
            and set(obs.wrap) <= {"none"}
        ):
            raise ValueError(
                f"{env.name}: DrakeStepModel needs the observation to be the whole plant "
                "state [q; v], unscaled and unwrapped"
            )
        if env.action_low is None:
            raise ValueError(f"{env.name}: DrakeStepModel needs a box action space")
        self.env, self.state_dim, self.action_dim = env, nx, env.action_dim
        builder = DiagramBuilder()
        parts = add_task(builder, env, COMMAND_INPUT)
        handle = parts.handle
        builder.ExportInput(parts.driver.get_input_port(), "command")
        self._diagram = builder.Build()
        self._handle = handle
        self._simulator = Simulator(self._diagram)
        ApplySimulatorConfig(env.scenario.simulator, self._simulator)
        self._mixture = env.actuator_noise
        if self._mixture is not None:
            w, mean, std = self._mixture
            self._mixture = (np.cumsum(w), mean, std)

    def fit(self, X, Y) -> DrakeStepModel:
        return self

    def _noise(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self._mixture is None:
            return np.zeros((n, self.action_dim))
        cum, mean, std = self._mixture
        size = (n, self.action_dim)
        k = np.minimum(np.searchsorted(cum, rng.random(size), side="right"), cum.size - 1)
        return mean[k] + std[k] * rng.standard_normal(size)

    def sample(self, X, rng) -> np.ndarray:
        x = np.asarray(X, dtype=float)
        ds, da = self.state_dim, self.action_dim
        if x.ndim != 2 or x.shape[1] != ds + da:
            raise ValueError(f"X has shape {x.shape}, expected (n, {ds + da}) = (s, a) rows")
        rng = np.random.default_rng(rng)
        low, high = self.env.action_low, self.env.action_high
        commands = np.clip(np.clip(x[:, ds:], low, high) + self._noise(rng, x.shape[0]), low, high)
        period = self.env.control_period
        context = self._simulator.get_mutable_context()
        port = self._diagram.get_input_port(0)
        out = np.empty((x.shape[0], ds))
        for i in range(x.shape[0]):
            context.SetTime(0.0)
            self._handle.set_state(context, x[i, :ds])
            port.FixValue(context, commands[i])
            self._simulator.Initialize()
            self._simulator.AdvanceTo(period)
            out[i] = self._handle.get_state(context)
        if not np.all(np.isfinite(out)):
            raise ValueError("the simulated next states contain NaN or inf")
        return out
