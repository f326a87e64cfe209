"""One episode of a task's diagram: the diagram built once with its loggers and simulator,
then reset, started and advanced to the horizon, episode after episode.

:class:`EpisodeRunner` holds what :class:`~statrl_drake.drake.env.DrakeEnv` builds per
policy size (the diagram, its simulator and context, the plant handle, the policy system,
the state loggers and the step budget) and runs one episode from a start state and policy
parameters: it resets the context (time 0, default state and parameters), sets the state,
the parameters and the policy's Generator, forgets the integrator's step-size history
(:func:`fresh_integrator`), and advances to ``horizon * control_period``. A failure becomes
the :class:`~statrl_drake.drake.errors.RolloutError` that says why
(:meth:`EpisodeRunner.failure`).

Every episode is bounded: its start state and its logged states must lie in the scenario's
``limits.state_bounds``, and a continuous plant under an error-controlled integrator may take
at most ``max_steps_per_period`` simulator steps per control period (counted by a
:class:`StepBudget` monitor), so an extreme state ends in
:class:`~statrl_drake.drake.errors.SimulationDiverged` instead of an integrator shrinking its
steps forever.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import VectorLogSink

from statrl_drake.data import Episodes
from statrl_drake.drake.diagram import TaskParts
from statrl_drake.drake.errors import InvalidActionError, RolloutError, SimulationDiverged
from statrl_drake.drake.plant import PlantHandle, StateBounds
from statrl_drake.drake.scenario import Scenario
from statrl_drake.drake.systems import PolicySystem
from statrl_drake.drake.systems import SimulationDiverged as StateDiverged

__all__ = ["EpisodeRunner", "StepBudget", "fresh_integrator", "steps_can_shrink"]


class StepBudget:
    """A simulator monitor that fails the simulation after ``limit`` steps."""

    def __init__(self) -> None:
        self.limit = 0
        self.steps = 0
        self._ok = EventStatus.Succeeded()  # made once: the monitor runs at every step

    def start(self, limit: int) -> None:
        """Count from zero again, allowing ``limit`` steps."""
        self.limit, self.steps = int(limit), 0

    @property
    def exceeded(self) -> bool:
        return self.steps > self.limit

    def __call__(self, context) -> EventStatus:
        self.steps += 1
        if self.steps > self.limit:
            return EventStatus.Failed(None, f"more than {self.limit} simulator steps")
        return self._ok


class _BadAction(ValueError):
    """A recorded action or command is not finite (raised inside :meth:`EpisodeRunner.run`)."""


def steps_can_shrink(s: Scenario) -> bool:
    """Whether the simulator's step count is unbounded: a continuous plant under an
    error-controlled integrator (a discrete plant or a fixed step takes a known number of
    steps, so no monitor is installed and no time is spent counting)."""
    continuous = s.plant.kind == "multibody" and s.plant.time_step == 0
    return continuous and bool(s.simulator.use_error_control)


def fresh_integrator(simulator: Simulator, s: Scenario) -> None:
    """Forget the step-size history, so that an episode does not depend on the one before.

    ``Reset`` keeps the target accuracy but not the maximum step, so that is set again;
    integrators without an error estimate (run in fixed-step mode by ApplySimulatorConfig)
    stay in it.
    """
    integrator = simulator.get_mutable_integrator()
    fixed = integrator.get_fixed_step_mode()
    integrator.Reset()
    integrator.set_maximum_step_size(s.simulator.max_step_size)
    integrator.set_fixed_step_mode(fixed)
    if s.simulator.use_error_control and not fixed:
        integrator.set_target_accuracy(s.simulator.accuracy)


@dataclass
class EpisodeRunner:
    """A task's diagram with a policy, built once, and the limits its episodes run under."""

    diagram: object
    simulator: Simulator
    context: object
    handle: PlantHandle
    policy_system: PolicySystem
    logger: VectorLogSink | None
    frame_logger: VectorLogSink | None = None
    budget: StepBudget | None = None
    scenario: Scenario | None = None
    bounds: StateBounds | None = None
    max_steps_per_period: int = 0

    @classmethod
    def build(
        cls,
        builder: DiagramBuilder,
        parts: TaskParts,
        scenario: Scenario,
        bounds: StateBounds | None = None,
        *,
        frame_period: float | None = None,
        max_steps_per_period: int = 0,
        log_states: bool = True,
    ) -> EpisodeRunner:
        """Add the state loggers (at the control period and, with ``frame_period``, at that
        period) to ``builder`` holding the task's ``parts``, build the diagram and its
        simulator (the scenario's ``simulator`` config, and a :class:`StepBudget` where
        :func:`steps_can_shrink`)."""
        handle = parts.handle
        nx = handle.n_state
        logger = frame_logger = None
        if log_states:
            logger = builder.AddNamedSystem("state_log", VectorLogSink(nx, scenario.control_period))
            builder.Connect(handle.state_port, logger.get_input_port())
        if frame_period is not None:
            frame_logger = builder.AddNamedSystem("frame_log", VectorLogSink(nx, frame_period))
            builder.Connect(handle.state_port, frame_logger.get_input_port())
        diagram = builder.Build()
        simulator = Simulator(diagram)
        ApplySimulatorConfig(scenario.simulator, simulator)
        budget = None
        if log_states and steps_can_shrink(scenario):
            budget = StepBudget()
            simulator.set_monitor(budget)
        return cls(
            diagram,
            simulator,
            simulator.get_mutable_context(),
            handle,
            parts.driver,
            logger,
            frame_logger,
            budget,
            scenario,
            bounds,
            int(max_steps_per_period),
        )

    def run(
        self, x0: np.ndarray, theta: np.ndarray, rng: np.random.Generator, t_max: int
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The logged plant states ``(T+1, nx)`` of one episode and the policy system's
        record of it (:meth:`PolicySystem.record`, assembled once)."""
        context = self.context
        period = float(self.scenario.control_period)
        self.diagram.SetDefaultContext(context)
        context.SetTime(0.0)
        self.policy_system.clear_record()
        violation = self.bounds.first_violation(x0[None, :])
        if violation is not None:
            raise StateDiverged(f"the start state is out of bounds: {violation[1]}")
        self.handle.set_state(context, x0)
        self.policy_system.set_params(context, theta)
        self.policy_system.rng = rng
        log = self.logger.FindMutableLog(context)
        log.Clear()
        if self.frame_logger is not None:
            self.frame_logger.FindMutableLog(context).Clear()
        fresh_integrator(self.simulator, self.scenario)
        if self.budget is not None:
            self.budget.start(t_max * self.max_steps_per_period)
        self.simulator.Initialize()
        try:
            self.simulator.AdvanceTo(t_max * period)
        except RuntimeError as err:
            if self.budget is not None and self.budget.exceeded:
                raise StateDiverged(
                    f"the episode needed more than {self.budget.limit} simulator steps "
                    f"({self.max_steps_per_period} per control period, "
                    "limits.max_steps_per_period): the integrator kept shrinking its steps, "
                    "as it does on an extreme state"
                ) from err
            raise
        record = self.policy_system.record()
        _check_recorded_actions(self.policy_system, record)
        data = np.array(log.data()).T
        if data.shape[0] != t_max + 1 or len(record[1]) != t_max:
            raise RuntimeError(
                f"logged {data.shape[0]} states and {len(record[1])} "
                f"decisions, expected {t_max + 1} and {t_max} (control period timing)"
            )
        if not np.all(np.isfinite(data)):
            first = int(np.argwhere(~np.all(np.isfinite(data), axis=1))[0, 0])
            context.SetTime(first * period)
            raise StateDiverged(f"the state is not finite at t = {first * period:.4g} s")
        violation = self.bounds.first_violation(data)
        if violation is not None:
            row, what = violation
            context.SetTime(row * period)
            raise StateDiverged(f"at t = {row * period:.4g} s {what}")
        return data, record

    def frames(self) -> tuple[np.ndarray, np.ndarray]:
        """``(times (F,), states (F, nx))`` of the last episode at the frame period."""
        frame_log = self.frame_logger.FindLog(self.context)
        return np.array(frame_log.sample_times()), np.array(frame_log.data()).T

    def failure(
        self, err: Exception, task: str, k: int, finished: Episodes | None
    ) -> RolloutError | None:
        """The :class:`RolloutError` that episode ``k``'s failure ``err`` becomes (``None``
        for an error that is not the simulation's or the policy's: it propagates as is)."""
        try:
            _check_recorded_actions(self.policy_system)
        except _BadAction as bad:  # a NaN command can make the plant fail first
            err = bad
        time = self.context.get_time()
        if isinstance(err, StateDiverged):
            kind = SimulationDiverged
        elif isinstance(err, ValueError | TypeError | IndexError | KeyError) and not isinstance(
            err, FloatingPointError
        ):
            kind = InvalidActionError  # raised by the policy or by its action's conversion
            if not isinstance(err, _BadAction):
                err = f"the policy failed or returned an action the task cannot apply: {err!r}"
        elif isinstance(err, RuntimeError | FloatingPointError):
            kind = RolloutError
        else:
            return None
        message = f"{task}: episode {k} failed at t = {time:.4g} s: {err}"
        return kind(message, episode=k, time=time, episodes=finished)


def _check_recorded_actions(policy_system: PolicySystem, record=None) -> None:
    """Raise a ``ValueError`` if a decision so far produced a non-finite action
    (``record``: the system's :meth:`~PolicySystem.record`, if already assembled)."""
    _, raw, cmd = policy_system.record() if record is None else record
    for name, values in (("action", raw), ("command", cmd)):
        if len(values) == 0:
            continue
        values = np.asarray(values, dtype=float).reshape(len(values), -1)
        bad = ~np.all(np.isfinite(values), axis=1)
        if bad.any():
            first = int(np.argmax(bad))
            t = policy_system.decision_times()[first]
            raise _BadAction(f"the policy's {name} at t = {t:.4g} s is not finite: {values[first]}")
