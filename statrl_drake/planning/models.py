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

from typing import Protocol

import numpy as np

from statrl_drake.envs.model import ModelEnv

__all__ = [
    "DrakePlantReturns",
    "DrakeStepModel",
    "ModelEnvReturns",
    "OpenLoopModel",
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
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(a))):
        raise ValueError("states and actions must be finite")
    return s, a


def _discounted(rewards: list[np.ndarray], gamma: float) -> np.ndarray:
    r = np.stack(rewards, axis=1)  # (M, H)
    if not np.all(np.isfinite(r)):
        raise ValueError("the model's rewards contain NaN or inf")
    return r @ (gamma ** np.arange(r.shape[1]))


class ModelEnvReturns:
    """Open-loop returns on a :class:`~statrl_drake.model_based.ModelEnv`, in numpy.

    Per step: one :meth:`ModelEnv.step` (actions clipped into the env's box, one
    ``model.sample`` call on the whole batch, the state box), then the env's reward of
    ``(s, a, s')``.
    """

    def __init__(self, model_env: ModelEnv) -> None:
        if not isinstance(model_env, ModelEnv):
            raise TypeError(f"model_env must be a ModelEnv, got {type(model_env).__name__}")
        self.model_env = model_env
        self.action_low, self.action_high = model_env.action_low, model_env.action_high

    def returns(self, states, actions, gamma: float, rng: np.random.Generator) -> np.ndarray:
        s, a = _check_batch(states, actions)
        env, rewards = self.model_env, []
        for t in range(a.shape[1]):
            at = env.clip_actions(a[:, t])
            nxt = env.step(s, at, rng)
            rewards.append(env.reward(s, at, nxt))
            s = nxt
        return _discounted(rewards, gamma)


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
        env, rewards = self.model_env, []
        try:
            simulator.Initialize()
            for t in range(horizon):
                at = env.clip_actions(a[:, t])
                port.FixValue(context, at.ravel())
                simulator.AdvanceTo((t + 1) * self.period)
                nxt = held.get_value().reshape(m, -1).copy()
                rewards.append(env.reward(s, at, nxt))
                s = nxt
        finally:
            plant.reseed(0)  # hold no reference to the caller's Generator
        return _discounted(rewards, gamma)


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
