"""Scenarios: one YAML file per robot task, loaded into typed dataclasses.

A scenario says everything needed to build and run a task's diagram:

- ``plant``: a MultibodyPlant from Drake model directives (``kind: multibody``) whose files
  resolve through the package map of ``models/urdf/package.xml``
  (``package://statrl_drake_models/...``), or a registered discrete-time book system
  (``kind: mountain_car``); gravity, physics time step, joint-damping overrides, joints
  welded at a fixed angle;
- ``simulator``: Drake's :class:`~pydrake.systems.analysis.SimulatorConfig` (integrator and
  accuracy, used when the plant is continuous);
- ``control_period``: the RL step; the policy acts on a periodic event at this period;
- ``actuators``: the actuated joints, in action order, each optionally with PD gains (its
  action is then a target position, not a force);
- ``held_joints``: joints the policy does not command, held by a PD controller at a fixed
  target (e.g. the rest of a humanoid while two arm joints learn);
- ``observation``: which joint positions/velocities the policy sees, their units and wrapping;
- ``actions``: a discrete list of actuator vectors or a box, plus Gaussian action noise;
- ``initial_state``: a uniform box per joint (``low == high`` fixes a coordinate);
- ``reward``: a registered vectorised reward function and its parameters;
- ``horizon``: the episode length in control steps;
- ``limits`` (optional): the simulator steps an episode may take per control period, and
  boxes the plant's coordinates must stay in; an episode that exceeds either ends the
  rollout with :class:`~statrl_drake.drake.env.SimulationDiverged`;
- ``gamma`` (optional): the discount of the task's experiments;
- ``task`` (optional): the registered task class that runs the scenario
  (:data:`~statrl_drake.drake.registry.TASKS`), when it needs more than the rollout engine.

Optional sections add what a task needs beyond joints, actuators and a registered reward;
each is ``None`` (absent) unless the file has it:

- ``plant.arena``: a walled room with obstacles on the world body (collision and visual
  geometry), and ``plant.planar_joints``: a body moving in the floor plane ``(x, y, yaw)``;
- ``differential_drive`` and ``infrared``: a kinematic wheeled robot whose actions are wheel
  speeds and whose observation is its infrared sensors (the Khepera of §3.3.2);
- ``ball_on_tray`` and ``target_interpolator``: the observation of a ball in a tray's frame
  and the interpolation of target angles between decisions (the ball balancing of §8.3);
- ``camera``: an RGB camera on the scene, an observer of the plant (the acrobot of §6.3);
- ``grid``: a kinematic task on a grid of joint angles whose moves are checked for collisions
  (the two-joint arm of §3.3.1).

A scenario with ``differential_drive``, ``ball_on_tray`` or ``grid`` takes its observation
(and, for the kinematic ones, its dynamics) from that section, so it has no ``observation``
entries; it is run by its ``task``, not by a plain
:class:`~statrl_drake.drake.env.DrakeEnv`.

Loading (:func:`load_scenario`) checks the YAML against the schema (unknown keys and values
of the wrong type are reported with their full path, inside Drake's own types too) and the
values against each other (sizes, ranges, enumerations); the checks that need the model
(joint names, model files) and the reward registry (the reward's name and parameters) run
when the plant is built (:func:`statrl_drake.drake.env.DrakeEnv`): the physical validity of
every body's mass and inertia among them. Every error is a :class:`ScenarioError` that names
the file (:attr:`Scenario.origin`) and the field. Sizes are bounded so that no file can ask
for an endless episode or an unbounded allocation: :data:`MAX_FILE_BYTES`,
:data:`MAX_DEPTH`, :data:`MAX_HORIZON`, :data:`MAX_STEPS_PER_PERIOD`,
:data:`MAX_GRID_POINTS`.

The subpackage's modules, one idea each: :mod:`~statrl_drake.drake.scenario.schema` (the
dataclasses and the checks of their values), :mod:`~statrl_drake.drake.scenario.sections`
(the optional task sections), :mod:`~statrl_drake.drake.scenario.loading` (the file),
:mod:`~statrl_drake.drake.scenario.checks` (the error, the bounds and the value checks they
share) and :mod:`~statrl_drake.drake.scenario.files` (where model and scenario files are).
"""

from statrl_drake.drake.scenario.checks import (
    ACTION_KINDS,
    INTERPOLATIONS,
    MAX_DEPTH,
    MAX_FILE_BYTES,
    MAX_GRID_POINTS,
    MAX_HORIZON,
    MAX_STEPS_PER_PERIOD,
    OBSTACLE_SHAPES,
    PD_DAMPINGS,
    PLANT_KINDS,
    QUANTITIES,
    UNITS,
    WRAPS,
    ScenarioError,
)
from statrl_drake.drake.scenario.files import (
    PACKAGE_NAME,
    models_package_xml,
    package_map,
    resolve_model_file,
    systems_dir,
)
from statrl_drake.drake.scenario.loading import load_scenario
from statrl_drake.drake.scenario.schema import (
    ActionSpec,
    Actuator,
    HeldJoint,
    JointInitial,
    Limits,
    NoiseComponent,
    ObservationEntry,
    PdGains,
    PlantSpec,
    RewardSpec,
    Scenario,
    StateBound,
)
from statrl_drake.drake.scenario.sections import (
    ArenaObstacle,
    ArenaSpec,
    BallOnTraySpec,
    CameraSpec,
    DifferentialDriveSpec,
    GridJoint,
    GridSpec,
    InfraredSpec,
    PlanarJointSpec,
    TargetInterpolatorSpec,
    TouchSpec,
)

__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_GRID_POINTS",
    "MAX_HORIZON",
    "MAX_STEPS_PER_PERIOD",
    "ScenarioError",
    "PdGains",
    "Actuator",
    "HeldJoint",
    "ObservationEntry",
    "NoiseComponent",
    "ActionSpec",
    "JointInitial",
    "RewardSpec",
    "PlantSpec",
    "StateBound",
    "Limits",
    "ArenaObstacle",
    "ArenaSpec",
    "PlanarJointSpec",
    "DifferentialDriveSpec",
    "InfraredSpec",
    "BallOnTraySpec",
    "TargetInterpolatorSpec",
    "CameraSpec",
    "GridJoint",
    "TouchSpec",
    "GridSpec",
    "Scenario",
    "load_scenario",
    "models_package_xml",
    "systems_dir",
    "package_map",
    "resolve_model_file",
    # the enumerations of the schema's string fields, and the models' package name
    "ACTION_KINDS",
    "INTERPOLATIONS",
    "OBSTACLE_SHAPES",
    "PACKAGE_NAME",
    "PD_DAMPINGS",
    "PLANT_KINDS",
    "QUANTITIES",
    "UNITS",
    "WRAPS",
]
