"""A learned transition model as a stochastic Drake plant (ch. 10; DESIGN.md, Drake section).

:class:`ModelPlant` is a discrete-time LeafSystem whose discrete state is a batch of ``M``
states and whose periodic update draws every next state at once, ``s'_m ~ p-hat(s' | s_m,
a_m)``, from a fitted transition model's ``sample``. It takes the step of a
:class:`~statrl_drake.model_based.ModelEnv` (same action and state boxes, same single
``model.sample`` call on the whole batch with the same Generator), so a Drake simulation and
``ModelEnv.rollout`` with the same seed give the same trajectories.

Two ways to drive it: :func:`simulate_open_loop` fixes the action input per step (a given
action sequence); :class:`~statrl_drake.drake.model_rollout.ModelDiagram` closes the loop
with a batched policy system, the path ``m_pgpe(..., rollout="drake")`` takes.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem

from statrl_drake.envs.model import ModelEnv
from statrl_drake.rollout import check_count

__all__ = ["ModelPlant", "check_model_env", "check_period", "simulate_open_loop"]


def check_model_env(model_env) -> ModelEnv:
    """``model_env`` itself; a ``TypeError`` unless it is a :class:`ModelEnv`."""
    if not isinstance(model_env, ModelEnv):
        raise TypeError(f"model_env must be a ModelEnv, got {type(model_env).__name__}")
    return model_env


def check_period(period) -> float:
    """``period`` as a float; a ``ValueError`` unless it is a positive number of seconds."""
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period must be a positive number, got {period}")
    return float(period)


class ModelPlant(LeafSystem):
    """The stochastic plant ``s'_m ~ p-hat(. | s_m, a_m)``, ``m = 1..M``, of a fitted model.

    Ports
        Input ``actions``: the ``M x da`` actions, flattened row-major (row ``m`` is episode
        ``m``'s action). Output ``states``: the discrete state, ``M x ds`` flattened the
        same way.
    State
        One discrete state group of size ``M * ds``, updated every ``period`` seconds at
        ``k * period`` (``k = 0, 1, ...``): simulating to ``T * period`` takes ``T`` steps.
    Randomness
        The system holds a numpy Generator, :attr:`rng`, that each update passes to the
        model (one ``sample`` call for the whole batch). Drake does not reseed Python
        systems, so whoever resets an episode calls :meth:`reseed`.

    Parameters
    ----------
    model_env : ModelEnv
        The model and the boxes; the update is ``model_env.step(states, actions, rng)``.
    batch_size : int
        ``M``, the number of artificial episodes run side by side.
    state_dim, action_dim : int
        ``ds`` and ``da``.
    period : float
        Seconds per time step.
    seed : int
        Seed of the initial Generator.
    """

    def __init__(
        self,
        model_env: ModelEnv,
        batch_size: int,
        state_dim: int,
        action_dim: int,
        period: float = 1.0,
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.model_env = check_model_env(model_env)
        self.batch_size = check_count("batch_size", batch_size)
        self.state_dim = check_count("state_dim", state_dim)
        self.action_dim = check_count("action_dim", action_dim)
        self.period = check_period(period)
        self.rng = np.random.default_rng(seed)
        self._actions = self.DeclareVectorInputPort("actions", self.batch_size * self.action_dim)
        self._state = self.DeclareDiscreteState(self.batch_size * self.state_dim)
        self.DeclareStateOutputPort("states", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)

    def reseed(self, seed: int | np.random.SeedSequence | np.random.Generator) -> None:
        """Use ``np.random.default_rng(seed)`` from now on (call at each reset); a Generator
        is used itself, not copied, so the plant draws from the caller's stream."""
        self.rng = np.random.default_rng(seed)

    def _update(self, context, discrete_state) -> None:
        # Read-only views of the context's vectors: model_env.step does not write to them.
        s = context.get_discrete_state(self._state).get_value()
        a = self._actions.EvalBasicVector(context).get_value()
        states = s.reshape(self.batch_size, self.state_dim)
        actions = a.reshape(self.batch_size, self.action_dim)
        nxt = self.model_env.step(states, actions, self.rng)
        discrete_state.get_mutable_vector(self._state).SetFromVector(nxt.ravel())

    # ------------------------------------------------------------------ state
    def set_states(self, context, states: np.ndarray) -> None:
        """Write the ``(M, ds)`` batch of states into the (root or own) ``context``."""
        s = np.asarray(states, dtype=float)
        if s.ndim == 1 and self.state_dim == 1:
            s = s[:, None]
        if s.shape != (self.batch_size, self.state_dim):
            raise ValueError(
                f"states has shape {np.shape(states)}, expected ({self.batch_size}, "
                f"{self.state_dim})"
            )
        if not np.all(np.isfinite(s)):
            raise ValueError("states contains NaN or inf")
        self.GetMyMutableContextFromRoot(context).SetDiscreteState(self._state, s.ravel())

    def get_states(self, context) -> np.ndarray:
        """The ``(M, ds)`` batch of states held in the (root or own) ``context``."""
        x = self.GetMyContextFromRoot(context).get_discrete_state(self._state).CopyToVector()
        return x.reshape(self.batch_size, self.state_dim)


def simulate_open_loop(
    plant: ModelPlant, initial_states: np.ndarray, actions: np.ndarray, seed
) -> np.ndarray:
    """Simulate ``plant`` alone in a Drake Simulator under a fixed action sequence.

    ``actions`` has shape ``(T, M, da)``: at step ``t`` the ``actions`` input is fixed to
    ``actions[t]`` and the simulator advances one period, so the update at ``t * period``
    uses it. The plant is reseeded with ``seed`` first. Returns the ``(M, T+1, ds)`` states,
    laid out like ``Episodes.states``.
    """
    a = np.asarray(actions, dtype=float)
    m, da = plant.batch_size, plant.action_dim
    if a.ndim == 2 and da == 1:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[1:] != (m, da) or a.shape[0] < 1:
        raise ValueError(f"actions has shape {np.shape(actions)}, expected (T, {m}, {da})")
    simulator = Simulator(plant)
    context = simulator.get_mutable_context()
    plant.set_states(context, initial_states)
    plant.reseed(seed)
    port = plant.get_input_port(0)
    out = np.empty((m, a.shape[0] + 1, plant.state_dim))
    out[:, 0] = plant.get_states(context)
    simulator.Initialize()
    for t in range(a.shape[0]):
        port.FixValue(context, a[t].ravel())
        simulator.AdvanceTo((t + 1) * plant.period)
        out[:, t + 1] = plant.get_states(context)
    return out
