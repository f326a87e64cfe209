"""The one place a task's robot is wired into a diagram: plant, command source, actuation.

:func:`add_task` adds to a ``DiagramBuilder``

    plant --state--> [driver] --command--> actuation map (MatrixGain PD) --> plant

where the driver that produces the actuator command is one of

- a policy: a :class:`~statrl_drake.drake.systems.PolicySystem` acting at the control period
  on the plant state (what the rollout engine simulates, and what
  :meth:`DrakeEnv.build_diagram <statrl_drake.drake.env.DrakeEnv.build_diagram>` gives users);
- :data:`ACTION_INPUT`: an :class:`~statrl_drake.drake.systems.ActionToCommand` whose
  ``action`` input is set from outside, one step at a time (the Gymnasium bridge);
- :data:`COMMAND_INPUT`: a ``PassThrough`` of the actuator command itself, set from outside
  as it is (no action set, no clipping: the exact one-step model of the planners);
- a constant command vector: a ``ConstantVectorSource`` (the benchmark baseline);
- ``None``: the plant alone, its actuation left unconnected (replaying logged states
  through a visualiser).

and, if asked, an :class:`~statrl_drake.drake.systems.ObservationSystem` on the plant
state. Systems are added in that order (plant, observation, driver, actuation), so every
caller gets the same diagram for the same task. Loggers and visualisers are the caller's.

A task whose robot needs more than this (its own observer system, a command path other
than the PD actuation map) keeps the same wiring by defining hooks, methods of the ``env``
that :func:`add_task` calls where it would add its default part:

``add_observer(builder, handle) -> OutputPort``
    The observation the policy acts on, from systems the hook adds (the ball balancing
    task's ball-on-tray observer); the default is the plant state, which the
    :class:`~statrl_drake.drake.systems.PolicySystem` maps to the observation itself.
``policy_system(policy) -> PolicySystem``
    The driver for a policy (default :func:`policy_system_of`).
``add_command_path(builder, handle, command) -> dict``
    What turns the ``command`` port into the plant's actuation (ball balancing: a target
    interpolator and a PD law with gravity compensation); its systems by name, kept in
    :attr:`TaskParts.extra`. The default is the PD actuation map.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import ConstantVectorSource, PassThrough

from statrl_drake.drake.plant import PlantHandle, add_plant
from statrl_drake.drake.systems import (
    ActionToCommand,
    ObservationSystem,
    PolicySystem,
    add_actuation,
)

__all__ = ["ACTION_INPUT", "COMMAND_INPUT", "TaskParts", "add_task"]

ACTION_INPUT = "action_input"
"""Driver of :func:`add_task`: an ``action`` input port instead of a policy."""
COMMAND_INPUT = "command_input"
"""Driver of :func:`add_task`: the actuator command as an input, passed through as it is."""


@dataclass
class TaskParts:
    """What :func:`add_task` added to a builder.

    Attributes
    ----------
    handle:
        The plant (``handle.plant`` and ``handle.scene_graph`` for a MultibodyPlant), its
        ``state_port`` and actuation layout.
    driver:
        The system producing the command (PolicySystem, ActionToCommand or
        ConstantVectorSource), ``None`` without one.
    command:
        The driver's command output port (``None`` without a driver).
    observation:
        The ObservationSystem's output port, if one was asked for.
    diagram:
        The built diagram, when the parts were built into one of their own
        (:meth:`DrakeEnv.build_diagram <statrl_drake.drake.env.DrakeEnv.build_diagram>`
        without a builder); ``None`` while they sit in a caller's builder.
    extra:
        The systems a task's hooks added, by name (``add_observer``'s under
        ``"observer"``, ``add_command_path``'s under their own names).
    """

    handle: PlantHandle
    driver: object | None = None
    command: OutputPort | None = None
    observation: OutputPort | None = None
    diagram: object | None = None
    extra: dict = field(default_factory=dict)

    @property
    def policy_system(self) -> PolicySystem | None:
        """The driver if it is a :class:`PolicySystem`."""
        return self.driver if isinstance(self.driver, PolicySystem) else None


def policy_system_of(env, policy) -> PolicySystem:
    """The :class:`PolicySystem` of ``policy`` on ``env``'s task: its action set or box, the
    scenario's exploration and actuator noise, and the observation map over the plant state."""
    s = env.scenario
    a = s.actions
    box = a.kind == "box"
    return PolicySystem(
        policy,
        observation_size=env.observer.size,
        control_period=s.control_period,
        action_values=None if box else np.asarray(a.values, dtype=float),
        box_low=np.asarray(a.low, dtype=float) if box else None,
        box_high=np.asarray(a.high, dtype=float) if box else None,
        noise_std=np.asarray(a.noise_std, dtype=float) if a.noise_std else None,
        actuator_noise=env.actuator_noise,
        action_dim=s.action_dim,
        observer=env.observer,
        state_size=env.plant_state_dim,
        # A discrete MultibodyPlant steps at the control instants: the decision must come
        # first (an unrestricted update). Otherwise a discrete update decides the same.
        update="unrestricted" if _steps_at_decisions(s) else "discrete",
    )


def _steps_at_decisions(scenario) -> bool:
    """Whether the plant has discrete updates at the control instants: a discrete
    MultibodyPlant (``plant.time_step > 0``). The mountain car steps half a period after."""
    return scenario.plant.kind == "multibody" and scenario.plant.time_step > 0


def add_task(builder: DiagramBuilder, env, driver=None, *, observation: bool = False) -> TaskParts:
    """Add ``env``'s task to ``builder`` with the command from ``driver``.

    Parameters
    ----------
    builder:
        The builder to add to (nothing is built here).
    env:
        A :class:`~statrl_drake.drake.env.DrakeEnv` (its scenario, observation map, action
        set and noise are used).
    driver:
        A policy (anything with ``n_params``, ``params``, ``sample``), :data:`ACTION_INPUT`,
        :data:`COMMAND_INPUT`, a constant command ``(da,)`` array, or ``None`` (see the
        module docstring).
    observation:
        Also add an ObservationSystem on the plant state.
    """
    handle = add_plant(builder, env.scenario)
    nx = handle.n_state
    parts = TaskParts(handle)
    policy_input = handle.state_port
    add_observer = getattr(env, "add_observer", None)
    if add_observer is not None:
        policy_input = parts.observation = add_observer(builder, handle)
        parts.extra["observer"] = policy_input.get_system()
    elif observation:
        obs = builder.AddNamedSystem("observation", ObservationSystem(env.observer, nx))
        builder.Connect(handle.state_port, obs.get_input_port())
        parts.observation = obs.get_output_port()
    if driver is None:
        return parts
    if isinstance(driver, str) and driver == COMMAND_INPUT:
        system = builder.AddNamedSystem("command", PassThrough(env.action_dim))
        command = system.get_output_port()
    elif isinstance(driver, str):
        if driver != ACTION_INPUT:
            raise ValueError(
                f"driver must be a policy, {ACTION_INPUT!r}, {COMMAND_INPUT!r}, an array or None"
            )
        if env.discrete:
            system = ActionToCommand(action_values=env.action_values)
        else:
            system = ActionToCommand(box_low=env.action_low, box_high=env.action_high)
        system = builder.AddNamedSystem("action_to_command", system)
        command = system.get_output_port()
    elif isinstance(driver, np.ndarray | list | tuple):
        value = np.asarray(driver, dtype=float).reshape(-1)
        if value.shape != (env.action_dim,):
            raise ValueError(f"a constant command needs {env.action_dim} entries, got {value}")
        system = builder.AddNamedSystem("command", ConstantVectorSource(value))
        command = system.get_output_port()
    else:
        make = getattr(env, "policy_system", None)
        system = make(driver) if make is not None else policy_system_of(env, driver)
        system = builder.AddNamedSystem("policy", system)
        builder.Connect(policy_input, system.get_input_port())
        command = system.GetOutputPort("command")
    add_command_path = getattr(env, "add_command_path", None)
    if add_command_path is not None:
        parts.extra.update(add_command_path(builder, handle, command))
    else:
        actuation = add_actuation(builder, handle.layout, command, handle.state_port, nx)
        builder.Connect(actuation, handle.actuation_port)
    parts.driver, parts.command = system, command
    return parts
