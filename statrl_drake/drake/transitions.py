"""A task's transitions as the reward sees them: :class:`~statrl_drake.drake.rewards.StepData`
from logged plant states (the rollout engine's reward) or from observations alone (the
reward ``r(s, a, s')`` a learned transition model's artificial rollouts need).

The two agree wherever the observation holds what the reward reads: an observed joint's
value is read off the observation back in plant units, a welded joint is its constant, a
box action is clipped into the box as the engine clips the command, and a discrete action
is its command vector.
"""

from __future__ import annotations

import numpy as np

from statrl_drake.drake.plant import PlantHandle
from statrl_drake.drake.rewards import JointValues, StepData, UnobservedCommands
from statrl_drake.drake.scenario import Scenario
from statrl_drake.drake.systems import Observer

__all__ = ["Transitions"]


class Transitions:
    """The :class:`StepData` of a scenario's transitions.

    Parameters
    ----------
    scenario:
        The task's scenario (its actuators, fixed joints, observation and action set).
    handle:
        The plant's :class:`~statrl_drake.drake.plant.PlantHandle` (the joints' indices in
        the state ``[q; v]``).
    observer:
        The scenario's observation map (:func:`~statrl_drake.drake.plant.make_observer`).
    """

    def __init__(self, scenario: Scenario, handle: PlantHandle, observer: Observer) -> None:
        self.scenario = scenario
        self.handle = handle
        self.observer = observer
        actuators = scenario.actuators
        self.command_joints = tuple(a.joint for a in actuators)
        """The actuated joint of each action entry, in action order."""
        self.command_kp = np.array([a.pd.kp if a.pd is not None else 0.0 for a in actuators])
        self.command_kd = np.array([a.pd.kd if a.pd is not None else 0.0 for a in actuators])
        self.fixed_joints = {j: float(v) for j, v in scenario.plant.fixed_joints.items()}
        """The joints welded at a constant position (``plant.fixed_joints``)."""
        self.observed_index: dict[tuple[str, str], int] = {}
        """``(quantity, joint) ->`` the first observation entry holding it."""
        for k, entry in enumerate(scenario.observation):
            self.observed_index.setdefault((entry.quantity, entry.joint), k)

    def joint_values(self, x: np.ndarray, quantity: str) -> JointValues:
        """Joint -> values of plant states ``x (..., nx)``; welded joints as constants."""
        handle = self.handle
        index = handle.position_index if quantity == "position" else handle.velocity_index
        known = {j: x[..., i] for j, i in index.items()}
        for j, value in self.fixed_joints.items():
            known[j] = np.full(x.shape[:-1], value if quantity == "position" else 0.0)
        return JointValues(known, quantity, handle.position_index)

    def observed_values(self, obs: np.ndarray, quantity: str) -> JointValues:
        """Joint -> values read off observations ``(..., ds)`` (back in plant units)."""
        known = {
            j: obs[..., k] / self.observer.scale[k]
            for (q, j), k in self.observed_index.items()
            if q == quantity
        }
        for j, value in self.fixed_joints.items():
            known[j] = np.full(obs.shape[:-1], value if quantity == "position" else 0.0)
        return JointValues(known, quantity, self.handle.position_index)

    def of_plant_states(
        self, plant_states: np.ndarray, commands: np.ndarray, actions: np.ndarray | None = None
    ) -> StepData:
        """The :class:`StepData` of logged plant states ``(..., T+1, nx)`` and the commands
        ``(..., T, da)`` (and recorded actions) between them: what the engine's reward sees."""
        x = np.asarray(plant_states, dtype=float)
        before, after = x[..., :-1, :], x[..., 1:, :]
        commands = np.asarray(commands, dtype=float)
        return self._step_data(
            self.observer(before),
            self.observer(after),
            lambda which, quantity: self.joint_values(after if which else before, quantity),
            commands,
            commands if actions is None else np.asarray(actions),
        )

    def of_observations(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray
    ) -> StepData:
        """The :class:`StepData` of transitions given as observations: ``states`` and
        ``next_states`` ``S + (ds,)``, ``actions`` ``S`` indices or ``S + (da,)``."""
        s = np.asarray(states, dtype=float)
        nxt = np.asarray(next_states, dtype=float)
        ds = self.observer.size
        if s.shape != nxt.shape or s.ndim < 1 or s.shape[-1] != ds:
            names = ", ".join(f"{e.joint}.{e.quantity}" for e in self.scenario.observation)
            raise ValueError(
                f"states {s.shape} and next_states {nxt.shape} must both be (..., "
                f"{ds}) observations ({names})"
            )
        recorded, commands = self.commands_of_actions(actions, s.shape[:-1])
        return self._step_data(
            s,
            nxt,
            lambda which, quantity: self.observed_values(nxt if which else s, quantity),
            commands,
            recorded,
        )

    def _step_data(self, before, after, values, commands, actions) -> StepData:
        """``values(which, quantity)``: the joint values before (0) or after (1) the step."""
        return StepData(
            observations=after,
            positions=values(1, "position"),
            velocities=values(1, "velocity"),
            commands=commands,
            previous_observations=before,
            previous_positions=values(0, "position"),
            previous_velocities=values(0, "velocity"),
            actions=actions,
            command_joints=self.command_joints,
            command_kp=self.command_kp,
            command_kd=self.command_kd,
        )

    def commands_of_actions(self, actions: np.ndarray, batch: tuple[int, ...]):
        """``(actions as recorded, commands)`` of actions given in observation space."""
        a = np.asarray(actions)
        spec = self.scenario.actions
        if spec.kind == "discrete":
            n_actions = len(spec.values)
            if a.shape == batch + (1,):
                a = a[..., 0]
            if a.shape != batch:
                raise ValueError(f"actions has shape {a.shape}, expected {batch} (indices)")
            index = np.asarray(a, dtype=float)
            if not np.all((index == np.round(index)) & (index >= 0) & (index < n_actions)):
                raise ValueError(f"actions must be indices in [0, {n_actions}), got {a}")
            index = index.astype(np.int64)
            if any(spec.noise_std):
                return index, UnobservedCommands()
            return index, np.asarray(spec.values, dtype=float)[index]
        da = len(self.scenario.actuators)
        if a.shape != batch + (da,):
            raise ValueError(f"actions has shape {a.shape}, expected {batch + (da,)}")
        low, high = np.asarray(spec.low, dtype=float), np.asarray(spec.high, dtype=float)
        clipped = np.clip(np.asarray(a, dtype=float), low, high)
        return clipped, clipped
