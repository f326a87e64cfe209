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

Loading checks the YAML against the schema (unknown keys and values of the wrong type are
reported with their full path, inside Drake's own types too) and the values against each
other (sizes, ranges, enumerations); the checks that need the model (joint names, model
files) and the reward registry (the reward's name and parameters) run when the plant is
built (:func:`statrl_drake.drake.env.DrakeEnv`): the physical validity of every body's
mass and inertia among them. Every error is a :class:`ScenarioError` that names the file
(:attr:`Scenario.origin`) and the field. Sizes are bounded so that no file can ask for an
endless episode or an unbounded allocation: :data:`MAX_FILE_BYTES`, :data:`MAX_DEPTH`,
:data:`MAX_HORIZON`, :data:`MAX_STEPS_PER_PERIOD`, :data:`MAX_GRID_POINTS`.
"""

import copy
import dataclasses
import math
import os
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.parsing import ModelDirective, PackageMap
from pydrake.systems.analysis import SimulatorConfig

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
]

PACKAGE_NAME = "statrl_drake_models"
_PACKAGE_DIR = Path(__file__).resolve().parents[1]


def _data_dir(name: str) -> Path:
    """``models/`` or ``systems/``: inside the installed package (a wheel ships them as
    ``statrl_drake/models`` and ``statrl_drake/systems``), else beside the package in the
    source tree (a checkout or an editable install)."""
    inside = _PACKAGE_DIR / name
    return inside if inside.is_dir() else _PACKAGE_DIR.parent / name


MAX_FILE_BYTES = 1 << 20
"""The largest scenario file read (1 MiB; the book's are under 5 kB)."""
MAX_DEPTH = 64
"""The deepest nesting of mappings and lists a scenario file may have (the schema's is 8)."""
MAX_HORIZON = 100_000
"""The longest episode a scenario may ask for, in control steps (the book's longest is 300;
at the rollout engine's speed 100,000 steps of the humanoid take minutes, not weeks)."""
MAX_STEPS_PER_PERIOD = 1_000_000
"""The most simulator steps a control period may take: ``limits.max_steps_per_period`` and,
for a discrete plant, ``control_period / plant.time_step`` are bounded by it."""
MAX_GRID_POINTS = 1_000_000
"""The most joint-angle grid points of a ``grid`` task (the book's arm has 2,145)."""

QUANTITIES = ("position", "velocity")
WRAPS = ("none", "zero_to_two_pi", "minus_pi_to_pi")
UNITS = ("rad", "deg", "m")
PLANT_KINDS = ("multibody", "mountain_car")
PD_DAMPINGS = ("controller", "joint")
ACTION_KINDS = ("discrete", "box")
OBSTACLE_SHAPES = ("box", "cylinder")
INTERPOLATIONS = ("book", "continuous")


class ScenarioError(ValueError):
    """A scenario file or object is invalid; the message names the file and the field."""


def models_package_xml() -> Path:
    """``models/urdf/package.xml``, the manifest of the ``statrl_drake_models`` package."""
    return _data_dir("models") / "urdf" / "package.xml"


def systems_dir() -> Path:
    """The directory of the scenario files, ``systems/``."""
    return _data_dir("systems")


def package_map() -> PackageMap:
    """A Drake PackageMap that knows ``statrl_drake_models`` (and Drake's own packages)."""
    packages = PackageMap()
    packages.AddPackageXml(str(models_package_xml()))
    return packages


def resolve_model_file(uri: str, packages: PackageMap | None = None) -> Path:
    """The file a model URI (``package://pkg/rel`` or a path) points to; raises if absent."""
    packages = package_map() if packages is None else packages
    if uri.startswith("package://"):
        name, _, relative = uri[len("package://") :].partition("/")
        if not packages.Contains(name):
            raise FileNotFoundError(f"unknown package {name!r} in {uri!r}")
        path = Path(packages.GetPath(name)) / relative
    elif uri.startswith("file://"):
        path = Path(uri[len("file://") :])
    else:
        path = Path(uri)
    if not path.is_file():
        raise FileNotFoundError(f"{uri!r} resolves to {path}, which does not exist")
    return path


# --------------------------------------------------------------------- schema
@dataclass
class PdGains:
    """Gains of a joint PD controller, ``u = kp (q_target - q) - kd v``."""

    kp: float = 0.0
    """Proportional gain [N m/rad or N/m]."""
    kd: float = 0.0
    """Derivative gain [N m s/rad or N s/m]."""


@dataclass
class Actuator:
    """One actuated joint; the order of ``Scenario.actuators`` is the order of an action."""

    joint: str = ""
    """Joint name in the plant (for ``mountain_car``: the coordinate ``car``)."""
    pd: PdGains | None = None
    """If set, this actuator's action is a target position tracked by a PD controller."""


@dataclass
class HeldJoint:
    """A joint outside the action, held at ``target`` by a PD controller (fixed target)."""

    joint: str = ""
    """Joint name in the plant."""
    target: float = 0.0
    """Target position [rad or m], constant over the episode."""
    pd: PdGains = field(default_factory=PdGains)
    """Gains of its controller ``u = kp (target - q) - kd v``."""


@dataclass
class ObservationEntry:
    """One component of the observation vector."""

    joint: str = ""
    """Joint (coordinate) name."""
    quantity: str = "position"
    """``position`` or ``velocity``."""
    units: str = "rad"
    """``rad`` (angles and angular rates), ``deg`` (converted from rad) or ``m`` (lengths)."""
    wrap: str = "none"
    """For angle positions: ``none``, ``zero_to_two_pi`` or ``minus_pi_to_pi``."""
    bounds: list[float] = field(default_factory=list)
    """Optional ``[low, high]`` the quantity is known to stay in (in ``units``), e.g. a
    state box the dynamics enforce; used for the Gymnasium observation space."""


@dataclass
class NoiseComponent:
    """One Gaussian component of a mixture of actuator noise (in the actuators' units)."""

    weight: float = 1.0
    """Probability of this component (the weights of a mixture sum to 1)."""
    mean: float = 0.0
    """Mean of the noise added to a command."""
    std: float = 0.0
    """Standard deviation of the noise added to a command."""


@dataclass
class ActionSpec:
    """The action space: a discrete list of actuator vectors, or a box."""

    kind: str = "discrete"
    """``discrete`` (an action is an index into ``values``) or ``box``."""
    values: list[list[float]] = field(default_factory=list)
    """Discrete: one actuator vector (one entry per actuator) per action."""
    low: list[float] = field(default_factory=list)
    """Box: lower bounds, one per actuator (the command is clipped into the box)."""
    high: list[float] = field(default_factory=list)
    """Box: upper bounds."""
    noise_std: list[float] = field(default_factory=list)
    """Standard deviation of Gaussian noise added to each actuator command; empty = none.
    Part of the action: the recorded action includes it (exploration noise)."""
    names: list[str] = field(default_factory=list)
    """Optional names of the discrete actions (one per entry of ``values``)."""
    clip: bool = True
    """Box: whether the command is clipped into the box (the rollout engine always clips).
    ``false`` (a task of its own, ``ball_on_tray``) passes the policy's action as it is;
    the box is then the range random actions and Gymnasium's action space span."""
    actuator_noise: list[NoiseComponent] = field(default_factory=list)
    """A Gaussian mixture drawn independently for every actuator at every decision and added
    to the command after the policy's action is recorded: a disturbance of the plant (the
    bimodal noise of Sugiyama 2015 §10.3.2), not part of the action. Empty = none."""


@dataclass
class JointInitial:
    """Uniform initial distribution of one coordinate; ``low == high`` fixes it."""

    joint: str = ""
    position: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """``[low, high]`` of the joint position (plant units: rad or m)."""
    velocity: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """``[low, high]`` of the joint velocity."""


@dataclass
class RewardSpec:
    """A reward function from the registry of :mod:`statrl_drake.drake.rewards` (or, for a
    task that computes its own reward, the reward that task names)."""

    name: str = ""
    params: dict[str, float] = field(default_factory=dict)
    """Keyword arguments of the reward; every value finite. A parameter whose name ends in
    ``_index`` (``observation_index``, ``theta1_index``) is an index into the observation."""


@dataclass
class ArenaObstacle:
    """A vertical prism standing on the floor: ``box`` (``size = [lx, ly]``, rotated by
    ``yaw_deg`` about its centre) or ``cylinder`` (``size = [radius]``)."""

    shape: str = "box"
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """``[x, y]`` of its centre [m]."""
    size: list[float] = field(default_factory=lambda: [0.1, 0.1])
    yaw_deg: float = 0.0


@dataclass
class ArenaSpec:
    """A rectangular room ``size = [x, y]`` (interior, centred at the origin), walled, with
    obstacles: collision and visual geometry on the plant's world body."""

    size: list[float] = field(default_factory=lambda: [0.8, 0.8])
    """Interior ``[x, y]`` [m]."""
    wall_thickness: float = 0.02
    wall_height: float = 0.05
    """Height of the walls and the obstacles [m]."""
    obstacles: list[ArenaObstacle] = field(default_factory=list)


@dataclass
class PlanarJointSpec:
    """A ``PlanarJoint`` ``(x, y, yaw)`` from the world to a body of the model: a robot
    moving on the floor (its three coordinates are not 1-dof joints)."""

    name: str = ""
    """Name of the joint."""
    body: str = ""
    """The body it moves (its frame), e.g. a mobile robot's ``base_link``."""


@dataclass
class PlantSpec:
    """What is simulated."""

    kind: str = "multibody"
    """``multibody`` (a MultibodyPlant from ``directives``) or ``mountain_car``."""
    directives: list[ModelDirective] = field(default_factory=list)
    """Drake model directives (``add_model``, ``add_weld``, ...)."""
    time_step: float = 0.0
    """MultibodyPlant time step [s]; 0 makes a continuous plant integrated by ``simulator``."""
    gravity: list[float] = field(default_factory=lambda: [0.0, 0.0, -9.81])
    use_sampled_output_ports: bool = True
    """Drake's MultibodyPlantConfig option of that name (discrete plants): ``false`` computes
    output ports from the current state instead of sampling them at each step, which makes
    a step about 30% cheaper when nothing reads contact results."""
    joint_damping: dict[str, float] = field(default_factory=dict)
    """Overrides of joints' viscous damping (e.g. 0 for an energy-conservation check)."""
    fixed_joints: dict[str, float] = field(default_factory=dict)
    """Joints replaced by welds at the given position [rad or m] (the model's zero pose is
    shifted by it): a robot whose body is fixed while some of its joints learn. They leave
    the state; they cannot be actuated, held, observed or initialised."""
    pd_damping: str = "controller"
    """Where the ``- kd v`` term of a joint PD controller acts: ``controller`` (the command
    path computes ``kp (target - q) - kd v``) or ``joint`` (``kd`` is added to the joint's
    viscous damping and the command path computes ``kp (target - q)`` only). The two are
    the same law; a discrete plant integrates joint damping implicitly, so ``joint`` keeps
    stiff, strongly damped PD joints stable at large time steps."""
    params: dict[str, float] = field(default_factory=dict)
    """Parameters of a non-multibody plant (``mountain_car``: MountainCarParams fields)."""
    planar_joints: list[PlanarJointSpec] = field(default_factory=list)
    """Bodies moving in the floor plane (multibody plants)."""
    arena: ArenaSpec | None = None
    """A walled arena with obstacles on the world body (multibody plants)."""


@dataclass
class StateBound:
    """A range one plant coordinate must stay in (plant units: rad, rad/s, m, m/s)."""

    joint: str = ""
    quantity: str = "position"
    """``position`` or ``velocity``."""
    bounds: list[float] = field(default_factory=list)
    """``[low, high]``; ``.inf`` leaves a side open."""


@dataclass
class Limits:
    """What one episode may cost and where its state may go.

    A state outside ``state_bounds`` (at the start or at a control instant) or an episode
    that needs more simulator steps than its budget ends the rollout with
    :class:`~statrl_drake.drake.env.SimulationDiverged`, which carries the episodes
    finished before. The budget stops an error-controlled integrator that shrinks its
    steps without limit on an extreme state; plants whose steps are fixed (discrete plants,
    fixed-step integrators) cannot run away and are not counted.
    """

    max_steps_per_period: int = 10000
    """Simulator steps allowed per control period, summed over the episode: an episode of
    ``T`` steps may take ``T * max_steps_per_period`` (the book's tasks need under ten)."""
    state_bounds: list[StateBound] = field(default_factory=list)
    """Ranges of plant coordinates; empty = unbounded."""


@dataclass
class DifferentialDriveSpec:
    """A kinematic two-wheeled robot on a ``plant.planar_joints`` joint: each action is a
    pair ``[left, right]`` of wheel speeds (``actions.values``, encoder pulses per 10 ms),
    integrated exactly along the arc for one control period, with wheel slip and heading
    noise. A move whose end pose or midpoint collides with the arena is refused. The
    task's ``reward`` is ``forward_without_collision`` with ``params`` ``forward`` (a
    forward move, action 0, that did not collide) and ``collision``."""

    joint: str = ""
    """The planar joint the robot moves on (``plant.planar_joints[].name``)."""
    body_radius: float = 0.0275
    """Radius of the robot's body [m]; its rim carries the sensors."""
    wheel_base: float = 0.053
    """Distance between the wheels [m]."""
    pulse_length: float = 8.0e-5
    """Distance one wheel-encoder pulse moves the wheel [m]."""
    wheel_noise: float = 0.1
    """Relative Gaussian noise on each wheel's speed per move (slip)."""
    heading_noise: float = 0.03
    """Gaussian noise on the heading per move [rad]."""
    start: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Fixed start pose ``[x, y, yaw_deg]`` (episodes start at random free poses unless
    asked to start here)."""


@dataclass
class InfraredSpec:
    """Infrared distance sensors on the rim of a ``differential_drive`` robot: the
    observation. A reading is ``max_value (1 - d / range)^exponent`` for an obstacle at
    distance ``d`` along the sensor's ray (0 beyond the range), plus Gaussian ``noise``
    when the ray hits, rounded and clipped to ``[0, max_value]``."""

    angles_deg: list[float] = field(default_factory=list)
    """Direction of each sensor's ray from the heading [deg], in observation order."""
    height: float = 0.018
    """Height of the rays above the floor [m]."""
    range: float = 0.05
    exponent: float = 2.0
    max_value: float = 1023.0
    noise: float = 40.0


@dataclass
class BallOnTraySpec:
    """The observation of a free ball on a tray: ``(x_roll, xdot_roll, x_pitch,
    xdot_pitch)``, its position and velocity in the tray's frame along the tray's y (roll)
    and x (pitch) axes; the start state places it at rest on the tray."""

    tray_frame: str = "tray"
    """The frame of the tray (origin at the centre of its top surface)."""
    ball_body: str = "ball"
    """The free body of the ball."""
    ball_radius: float = 0.02
    """Radius of the ball's sphere [m] (the start state sets it on the surface)."""
    tray_radius: float = 0.24
    """A ball whose centre is farther from the tray's centre than this has fallen off."""
    ball_start: list[float] = field(default_factory=lambda: [-0.05, 0.05])
    """``[low, high]`` of the uniform start position of the ball on each tray axis [m]."""
    pitch_axis_sign: float = 1.0
    """Orientation of ``x_pitch``: ``+1`` along the tray's +x axis, ``-1`` along -x (see
    :class:`~statrl_drake.drake.ball_balancing.BallBalancing`)."""
    gravity_compensation: bool = True
    """Add the constant torque that cancels gravity on the actuated joints at the nominal
    pose, the ball's weight at the tray's centre included."""


@dataclass
class TargetInterpolatorSpec:
    """Target angles interpolated between decisions and tracked by the actuators' PD gains
    (the book's §8.3): ``book`` gives ``a_t + u adot_t``, ``continuous`` gives
    ``a_{t-1} + u adot_t``, with ``adot_t = (a_t - a_{t-1}) / control_period``."""

    interpolation: str = "book"


@dataclass
class CameraSpec:
    """An RGB camera looking along the world's +y axis at the plane of motion, and the
    detector of a red end effector in its images (§6.3)."""

    width: int = 160
    height: int = 120
    """Image size [pixels]."""
    fov_y: float = 0.75
    """Vertical field of view [rad]."""
    distance: float = 2.0
    """Camera to the plane of motion [m]."""
    pixel_noise: float = 12.0
    """Standard deviation of the per-pixel Gaussian noise (0-255 scale)."""
    glare_prob: float = 0.05
    """Probability per frame of a red glare blob."""


@dataclass
class GridJoint:
    """One joint of a ``grid`` task and its range on the grid [deg]."""

    joint: str = ""
    range_deg: list[float] = field(default_factory=list)
    """``[first, last]`` grid angle [deg], ``last > first``."""


@dataclass
class TouchSpec:
    """The goal of a ``grid`` task: a robot body within ``distance`` of an object body."""

    robot_body: str = ""
    object_body: str = ""
    distance: float = 0.0
    """Largest signed distance [m] that counts as touching (the object is left out of the
    motion's collision checks, so the robot may press into it)."""


@dataclass
class GridSpec:
    """A kinematic task on a grid of joint angles (the arm of §3.3.1): an action moves one
    joint by one grid step up or down; a move leaving the grid or whose swept motion
    collides is refused; reward 1 for a move that touches the object."""

    model_instance: str = ""
    """The robot's model instance (``plant.directives``' ``add_model`` name)."""
    joints: list[GridJoint] = field(default_factory=list)
    step_deg: float = 5.0
    """Grid step [deg]."""
    edge_step_deg: float = 1.0
    """The collision checker tests configurations this far apart along a move [deg]."""
    touch: TouchSpec = field(default_factory=TouchSpec)
    start_deg: list[float] = field(default_factory=list)
    """Fixed start ``A`` (one angle per joint, a grid point); empty: the first free one."""


@dataclass
class Scenario:
    """A robot task; see the module docstring. Load with :func:`load_scenario`."""

    name: str = ""
    description: str = ""
    plant: PlantSpec = field(default_factory=PlantSpec)
    simulator: SimulatorConfig = field(default_factory=SimulatorConfig)
    control_period: float = 0.1
    horizon: int = 100
    actuators: list[Actuator] = field(default_factory=list)
    held_joints: list[HeldJoint] = field(default_factory=list)
    observation: list[ObservationEntry] = field(default_factory=list)
    actions: ActionSpec = field(default_factory=ActionSpec)
    initial_state: list[JointInitial] = field(default_factory=list)
    reward: RewardSpec = field(default_factory=RewardSpec)
    limits: Limits = field(default_factory=Limits)
    source: str = ""
    """Where the task comes from (book section)."""
    gamma: float | None = None
    """The discount of the task's experiments, in ``[0, 1)`` (``None``: theirs to choose)."""
    task: str = ""
    """The registered task (a key of :data:`~statrl_drake.drake.registry.TASKS`) that runs
    this scenario; empty: the task named like the scenario, else the rollout engine."""
    differential_drive: DifferentialDriveSpec | None = None
    infrared: InfraredSpec | None = None
    ball_on_tray: BallOnTraySpec | None = None
    target_interpolator: TargetInterpolatorSpec | None = None
    camera: CameraSpec | None = None
    grid: GridSpec | None = None

    # ----------------------------------------------------------- derived sizes
    @property
    def action_dim(self) -> int:
        return len(self.actuators)

    @property
    def observation_dim(self) -> int:
        return len(self.observation)

    @property
    def n_actions(self) -> int | None:
        return len(self.actions.values) if self.actions.kind == "discrete" else None

    @property
    def observation_section(self) -> str | None:
        """The section that makes the observation instead of ``observation`` entries
        (``infrared``, ``ball_on_tray``, ``grid``), or ``None``."""
        if self.differential_drive is not None:
            return "infrared"
        if self.ball_on_tray is not None:
            return "ball_on_tray"
        if self.grid is not None:
            return "grid"
        return None

    @property
    def kinematic(self) -> bool:
        """Whether the task is kinematic (``differential_drive``, ``grid``): its dynamics are
        not a simulated plant, so it has no actuators and no simulator."""
        return self.differential_drive is not None or self.grid is not None

    @property
    def origin(self) -> str:
        """The file this scenario was loaded from (its name if it was not loaded from one):
        what error messages about it name."""
        return self.__dict__.get("_origin") or self.name or "<scenario>"

    def with_box_actions(self) -> "Scenario":
        """A copy whose discrete action set becomes the box spanning it, per actuator
        (``[min, max]`` of ``actions.values``): the same robot with continuous commands, for
        the methods that need them (M-PGPE, the planners). ``noise_std`` stays, now part
        of the recorded action as on any box. A box scenario is returned as a copy."""
        out = copy.deepcopy(self)
        if self.actions.kind == "discrete":
            values = [list(v) for v in zip(*self.actions.values, strict=True)]
            out.actions.kind = "box"
            out.actions.low = [float(min(v)) for v in values]
            out.actions.high = [float(max(v)) for v in values]
            out.actions.values = []
        return out

    def validate(self, origin: str = "<scenario>") -> "Scenario":
        """Check the values against each other; raise :class:`ScenarioError` naming the field
        (and the file the scenario was loaded from, else ``origin``)."""
        _validate(self, self.__dict__.get("_origin") or origin)
        return self


# ---------------------------------------------------------------- loading
_LEAF_TYPES = (str, int, float, bool)


def _schema_fields(schema) -> dict | None:
    """Field name -> type of a dataclass or of a Drake serialisable type (``__fields__``)."""
    if dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    drake_fields = getattr(schema, "__fields__", None)
    if isinstance(drake_fields, tuple) and all(hasattr(f, "name") for f in drake_fields):
        return {f.name: f.type for f in drake_fields}
    return None


def _check_leaf(data, schema, where: str, origin: str) -> None:
    """Report a plain value of the wrong type with its path (Drake's messages omit it)."""
    if schema is bool or data is None:
        return
    if schema is int:
        ok = isinstance(data, int) and not isinstance(data, bool)
        expected = "an integer"
    elif schema is float:
        ok = isinstance(data, (int, float)) and not isinstance(data, bool)
        if isinstance(data, str):  # YAML 1.1 reads 1e-4 (no dot) as a string; Drake does not
            try:
                float(data)
                ok = True
            except ValueError:
                ok = False
        expected = "a number"
    elif schema is str:
        ok = isinstance(data, str)
        expected = "a string"
    else:
        return
    if not ok:
        raise ScenarioError(f"{origin}: {where}: expected {expected}, got {data!r}")


def _check_keys(data, schema, where: str, origin: str) -> None:
    """Report YAML keys the schema does not know and values of the wrong type, with their
    dotted path; Drake's own types (``SimulatorConfig``, model directives) included."""
    origin_type = typing.get_origin(schema)
    if origin_type is typing.Union or type(schema).__name__ == "UnionType":
        inner = [a for a in typing.get_args(schema) if a is not type(None)]
        if len(inner) == 1 and data is not None:
            _check_keys(data, inner[0], where, origin)
        return
    if origin_type is list:
        if not isinstance(data, list):
            raise ScenarioError(f"{origin}: {where}: expected a list, got {data!r}")
        (item,) = typing.get_args(schema)
        for i, value in enumerate(data):
            _check_keys(value, item, f"{where}[{i}]", origin)
        return
    if origin_type is dict:
        if not isinstance(data, dict):
            raise ScenarioError(f"{origin}: {where}: expected a mapping, got {data!r}")
        _, value_type = typing.get_args(schema)
        for key, value in data.items():
            if not isinstance(key, str):
                raise ScenarioError(f"{origin}: {where}: keys must be strings, got {key!r}")
            _check_keys(value, value_type, f"{where}.{key}", origin)
        return
    hints = _schema_fields(schema)
    if hints is None:
        _check_leaf(data, schema, where, origin)
        return
    if not isinstance(data, dict):
        raise ScenarioError(f"{origin}: {where or 'the file'} must be a mapping, got {data!r}")
    for key, value in data.items():
        path = f"{where}.{key}" if where else str(key)
        if not isinstance(key, str) or key not in hints:
            known = ", ".join(hints)
            raise ScenarioError(f"{origin}: unknown field {path!r} (known here: {known})")
        _check_keys(value, hints[key], path, origin)


def _depth(data, limit: int) -> int:
    """Nesting depth of parsed YAML, counted without recursion, up to ``limit + 1``."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, dict | list):
            continue
        deepest = max(deepest, depth)
        if deepest > limit:
            return deepest
        children = node.values() if isinstance(node, dict) else node
        stack.extend((child, depth + 1) for child in children)
    return deepest


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Load and validate ``systems/<task>.yaml``.

    A bare task name (``"cartpole"``) is looked up in :func:`systems_dir`.

    Raises
    ------
    ScenarioError
        For a missing, oversized (:data:`MAX_FILE_BYTES`) or too deeply nested
        (:data:`MAX_DEPTH`) file, YAML that does not fit the schema, or inconsistent values;
        the message names the file and the field.
    """
    p = Path(path)
    if not p.suffix and not p.is_file():  # a folder of that name in the cwd is not a scenario
        p = systems_dir() / f"{p.name}.yaml"
    if not p.is_file():
        raise ScenarioError(f"scenario file {str(path)!r} does not exist")
    origin = str(p)
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ScenarioError(
            f"{origin}: {size} bytes, more than a scenario may have ({MAX_FILE_BYTES})"
        )
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"{origin}: cannot be read as UTF-8 text: {err}") from err
    try:
        raw = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError) as err:
        raise ScenarioError(f"{origin}: not valid YAML: {err}") from err
    if raw is None:
        raise ScenarioError(f"{origin}: the file is empty; a scenario is a YAML mapping")
    if _depth(raw, MAX_DEPTH) > MAX_DEPTH:
        raise ScenarioError(f"{origin}: nested deeper than {MAX_DEPTH} levels")
    _check_keys(raw, Scenario, "", origin)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except Exception as err:  # noqa: BLE001 - Drake's parser raises several kinds
        raise ScenarioError(f"{origin}: {err}") from err
    scenario._origin = origin
    return scenario.validate(origin)


# ------------------------------------------------------------- validation
def _fail(origin: str, where: str, message: str) -> typing.NoReturn:
    raise ScenarioError(f"{origin}: {where}: {message}")


def _finite(x: float) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def _validate(s: Scenario, origin: str) -> None:
    _validate_plant(s.plant, origin)
    if not (_finite(s.control_period) and s.control_period > 0):
        _fail(origin, "control_period", f"must be a positive duration, got {s.control_period}")
    if s.plant.kind == "multibody" and s.plant.time_step > 0 and not s.kinematic:
        steps = s.control_period / s.plant.time_step
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            _fail(
                origin,
                "control_period",
                f"{s.control_period} is not a multiple of plant.time_step {s.plant.time_step}",
            )
        if steps > MAX_STEPS_PER_PERIOD:
            _fail(origin, "plant.time_step", f"{steps:.3g} plant steps per control period, "
                  f"more than {MAX_STEPS_PER_PERIOD}")  # fmt: skip
    if isinstance(s.horizon, bool) or int(s.horizon) != s.horizon or s.horizon < 1:
        _fail(origin, "horizon", f"must be a positive integer, got {s.horizon}")
    if s.horizon > MAX_HORIZON:
        _fail(origin, "horizon", f"{s.horizon} control steps, more than the maximum {MAX_HORIZON}")
    if s.gamma is not None and not (_finite(s.gamma) and 0 <= s.gamma < 1):
        _fail(origin, "gamma", f"must be in [0, 1), got {s.gamma}")
    _validate_sections(s, origin)
    if s.kinematic:
        for name in ("actuators", "held_joints", "observation", "initial_state"):
            if getattr(s, name):
                _fail(origin, name, f"a kinematic task ({_kinematic_section(s)}) has none")
    elif not s.actuators:
        _fail(origin, "actuators", "at least one actuated joint is needed")
    _validate_joint_entries(s, origin)
    if s.observation_section is not None and s.observation:
        _fail(origin, "observation", f"the observation comes from {s.observation_section}")
    if not s.observation and s.observation_section is None:
        _fail(origin, "observation", "at least one observed quantity is needed")
    for i, obs in enumerate(s.observation):
        where = f"observation[{i}]"
        if not obs.joint:
            _fail(origin, f"{where}.joint", "is empty")
        if obs.quantity not in QUANTITIES:
            _fail(origin, f"{where}.quantity", f"{obs.quantity!r} is not one of {QUANTITIES}")
        if obs.units not in UNITS:
            _fail(origin, f"{where}.units", f"{obs.units!r} is not one of {UNITS}")
        if obs.wrap not in WRAPS:
            _fail(origin, f"{where}.wrap", f"{obs.wrap!r} is not one of {WRAPS}")
        if obs.wrap != "none" and (obs.quantity != "position" or obs.units == "m"):
            _fail(origin, f"{where}.wrap", "only angle positions can be wrapped")
        if obs.bounds and (
            len(obs.bounds) != 2
            or not all(_finite(v) for v in obs.bounds)
            or obs.bounds[0] >= obs.bounds[1]
        ):
            _fail(
                origin, f"{where}.bounds", f"must be [low, high] with low < high, got {obs.bounds}"
            )
    if s.grid is None:
        n_commands = 2 if s.differential_drive is not None else len(s.actuators)
        _validate_actions(s.actions, n_commands, origin)
    for i, init in enumerate(s.initial_state):
        for name in ("position", "velocity"):
            lo_hi = getattr(init, name)
            where = f"initial_state[{i}].{name}"
            if len(lo_hi) != 2 or not all(_finite(v) for v in lo_hi):
                _fail(origin, where, f"must be [low, high] (two finite numbers), got {lo_hi}")
            if lo_hi[0] > lo_hi[1]:
                _fail(origin, where, f"low {lo_hi[0]} is above high {lo_hi[1]}")
        if not init.joint:
            _fail(origin, f"initial_state[{i}].joint", "is empty")
    _validate_reward(s, origin)
    _validate_simulator(s.simulator, origin)
    _validate_limits(s.limits, origin)


def _kinematic_section(s: Scenario) -> str:
    return "differential_drive" if s.differential_drive is not None else "grid"


def _validate_joint_entries(s: Scenario, origin: str) -> None:
    seen: set[str] = set()
    for i, act in enumerate(s.actuators):
        if not act.joint:
            _fail(origin, f"actuators[{i}].joint", "is empty")
        if act.joint in seen:
            _fail(origin, f"actuators[{i}].joint", f"{act.joint!r} is listed twice")
        seen.add(act.joint)
        if act.pd is not None:
            for gain in ("kp", "kd"):
                value = getattr(act.pd, gain)
                if not (_finite(value) and value >= 0):
                    _fail(origin, f"actuators[{i}].pd.{gain}", f"must be >= 0, got {value}")
    for i, held in enumerate(s.held_joints):
        where = f"held_joints[{i}]"
        if not held.joint:
            _fail(origin, f"{where}.joint", "is empty")
        if held.joint in seen:
            _fail(origin, f"{where}.joint", f"{held.joint!r} is already an actuator or held")
        seen.add(held.joint)
        if not _finite(held.target):
            _fail(origin, f"{where}.target", f"must be finite, got {held.target}")
        for gain in ("kp", "kd"):
            value = getattr(held.pd, gain)
            if not (_finite(value) and value >= 0):
                _fail(origin, f"{where}.pd.{gain}", f"must be >= 0, got {value}")
    for i, act in enumerate(s.actuators):
        if act.joint in s.plant.fixed_joints:
            _fail(origin, f"actuators[{i}].joint", f"{act.joint!r} is in plant.fixed_joints")
    for i, held in enumerate(s.held_joints):
        if held.joint in s.plant.fixed_joints:
            _fail(origin, f"held_joints[{i}].joint", f"{held.joint!r} is in plant.fixed_joints")
    if s.held_joints and s.plant.kind != "multibody":
        _fail(origin, "held_joints", "only a multibody plant has joints to hold")


def _validate_reward(s: Scenario, origin: str) -> None:
    if s.grid is not None:
        return  # the grid task's reward is its touch section
    if not s.reward.name:
        _fail(origin, "reward.name", "is empty")
    n_obs = len(s.observation) if s.observation_section is None else None
    for key, value in s.reward.params.items():
        where = f"reward.params.{key}"
        if not _finite(value):
            _fail(origin, where, f"must be a finite number, got {value!r}")
        if key.endswith("_index") and n_obs is not None:
            if value != int(value) or not 0 <= value < n_obs:
                _fail(origin, where, f"{value!r} is not an index of the observation "
                      f"({n_obs} entries: 0 to {n_obs - 1})")  # fmt: skip


def _validate_simulator(sim: SimulatorConfig, origin: str) -> None:
    from pydrake.systems.analysis import GetIntegrationSchemes

    schemes = tuple(GetIntegrationSchemes())
    if sim.integration_scheme not in schemes:
        _fail(origin, "simulator.integration_scheme",
              f"{sim.integration_scheme!r} is not one of {schemes}")  # fmt: skip
    for name in ("max_step_size", "accuracy"):
        value = getattr(sim, name)
        if not (_finite(value) and value > 0):
            _fail(origin, f"simulator.{name}", f"must be a positive number, got {value}")
    if not (_finite(sim.target_realtime_rate) and sim.target_realtime_rate >= 0):
        _fail(origin, "simulator.target_realtime_rate",
              f"must be >= 0, got {sim.target_realtime_rate}")  # fmt: skip


def _validate_limits(limits: Limits, origin: str) -> None:
    steps = limits.max_steps_per_period
    if (
        isinstance(steps, bool)
        or not isinstance(steps, int)
        or not 1 <= steps <= MAX_STEPS_PER_PERIOD
    ):
        _fail(origin, "limits.max_steps_per_period",
              f"must be an integer in [1, {MAX_STEPS_PER_PERIOD}], got {steps!r}")  # fmt: skip
    for i, bound in enumerate(limits.state_bounds):
        where = f"limits.state_bounds[{i}]"
        if not bound.joint:
            _fail(origin, f"{where}.joint", "is empty")
        if bound.quantity not in QUANTITIES:
            _fail(origin, f"{where}.quantity", f"{bound.quantity!r} is not one of {QUANTITIES}")
        b = bound.bounds
        if len(b) != 2 or any(math.isnan(v) for v in b) or not b[0] < b[1]:
            _fail(origin, f"{where}.bounds", f"must be [low, high] with low < high, got {b}")


def _validate_plant(plant: PlantSpec, origin: str) -> None:
    if plant.kind not in PLANT_KINDS:
        _fail(origin, "plant.kind", f"{plant.kind!r} is not one of {PLANT_KINDS}")
    if len(plant.gravity) != 3 or not all(_finite(g) for g in plant.gravity):
        _fail(origin, "plant.gravity", f"must be 3 finite numbers, got {plant.gravity}")
    if not (_finite(plant.time_step) and plant.time_step >= 0):
        _fail(origin, "plant.time_step", f"must be >= 0, got {plant.time_step}")
    for joint, position in plant.fixed_joints.items():
        if not _finite(position):
            _fail(origin, f"plant.fixed_joints.{joint}", f"must be finite, got {position}")
    if plant.fixed_joints and plant.kind != "multibody":
        _fail(origin, "plant.fixed_joints", "only a multibody plant has joints to fix")
    if plant.pd_damping not in PD_DAMPINGS:
        _fail(origin, "plant.pd_damping", f"{plant.pd_damping!r} is not one of {PD_DAMPINGS}")
    for joint, damping in plant.joint_damping.items():
        if not (_finite(damping) and damping >= 0):
            _fail(origin, f"plant.joint_damping.{joint}", f"must be >= 0, got {damping}")
    if plant.kind != "multibody" and (plant.planar_joints or plant.arena is not None):
        _fail(origin, "plant", "planar_joints and arena need a multibody plant")
    names = [j.name for j in plant.planar_joints]
    for i, joint in enumerate(plant.planar_joints):
        if not joint.name or not joint.body:
            _fail(origin, f"plant.planar_joints[{i}]", "needs a name and a body")
        if names.count(joint.name) > 1:
            _fail(origin, f"plant.planar_joints[{i}].name", f"{joint.name!r} is listed twice")
    if plant.arena is not None:
        _validate_arena(plant.arena, origin)
    if plant.kind == "multibody":
        if not plant.directives:
            _fail(origin, "plant.directives", "a multibody plant needs model directives")
        packages = package_map()
        kinds = ("add_model", "add_model_instance", "add_frame", "add_weld",
                 "add_collision_filter_group", "add_directives")  # fmt: skip
        for i, directive in enumerate(plant.directives):
            given = [k for k in kinds if getattr(directive, k) is not None]
            if len(given) != 1:
                # Drake's ProcessModelDirectives crashes the process on an empty directive.
                _fail(
                    origin, f"plant.directives[{i}]", f"needs exactly one of {kinds}, got {given}"
                )
            if directive.add_model is not None:
                try:
                    resolve_model_file(directive.add_model.file, packages)
                except FileNotFoundError as err:
                    _fail(origin, f"plant.directives[{i}].add_model.file", str(err))


def _positive(origin: str, where: str, value, upper: float = math.inf) -> None:
    if not (_finite(value) and 0 < value <= upper):
        bound = "" if upper == math.inf else f" and at most {upper:g}"
        _fail(origin, where, f"must be a positive number{bound}, got {value!r}")


def _validate_arena(a: ArenaSpec, origin: str) -> None:
    if len(a.size) != 2:
        _fail(origin, "plant.arena.size", f"need [x, y], got {a.size}")
    for k, v in enumerate(a.size):
        _positive(origin, f"plant.arena.size[{k}]", v, 1e3)
    _positive(origin, "plant.arena.wall_thickness", a.wall_thickness, 1e3)
    _positive(origin, "plant.arena.wall_height", a.wall_height, 1e3)
    for k, ob in enumerate(a.obstacles):
        where = f"plant.arena.obstacles[{k}]"
        if ob.shape not in OBSTACLE_SHAPES:
            _fail(origin, f"{where}.shape", f"must be one of {OBSTACLE_SHAPES}, got {ob.shape!r}")
        want = 2 if ob.shape == "box" else 1
        if len(ob.size) != want:
            _fail(origin, f"{where}.size", f"need {want} positive values, got {ob.size}")
        for v in ob.size:
            _positive(origin, f"{where}.size", v, 1e3)
        if len(ob.center) != 2 or not all(_finite(v) and abs(v) <= 1e3 for v in ob.center):
            _fail(origin, f"{where}.center", f"need [x, y], finite, got {ob.center}")
        if not _finite(ob.yaw_deg):
            _fail(origin, f"{where}.yaw_deg", f"must be finite, got {ob.yaw_deg}")


def _validate_sections(s: Scenario, origin: str) -> None:
    """The optional sections: each one's values, and the sections a task needs together."""
    kinds = [n for n in ("differential_drive", "ball_on_tray", "grid") if getattr(s, n)]
    if len(kinds) > 1:
        _fail(origin, kinds[1], f"a scenario is one task; it already has {kinds[0]}")
    drive = s.differential_drive
    if drive is not None:
        where = "differential_drive"
        if s.infrared is None:
            _fail(origin, "infrared", "a differential_drive robot observes its infrared sensors")
        if s.plant.arena is None:
            _fail(origin, "plant.arena", "a differential_drive robot moves in an arena")
        if drive.joint not in [j.name for j in s.plant.planar_joints]:
            _fail(origin, f"{where}.joint", f"{drive.joint!r} is not in plant.planar_joints")
        for name in ("body_radius", "wheel_base", "pulse_length"):
            _positive(origin, f"{where}.{name}", getattr(drive, name), 1e3)
        for name in ("wheel_noise", "heading_noise"):
            value = getattr(drive, name)
            if not (_finite(value) and 0 <= value <= 1e3):
                _fail(origin, f"{where}.{name}", f"must be >= 0, got {value!r}")
        if len(drive.start) != 3 or not all(_finite(v) for v in drive.start):
            _fail(origin, f"{where}.start", f"need [x, y, yaw_deg], finite, got {drive.start}")
        if s.actions.kind != "discrete":
            _fail(origin, "actions.kind", "a differential_drive robot has discrete actions")
    elif s.infrared is not None:
        _fail(origin, "infrared", "infrared sensors sit on a differential_drive robot")
    ir = s.infrared
    if ir is not None:
        if not 1 <= len(ir.angles_deg) <= 1024:
            _fail(origin, "infrared.angles_deg", "need between 1 and 1024 sensors")
        if not all(_finite(v) for v in ir.angles_deg):
            _fail(origin, "infrared.angles_deg", f"must be finite, got {ir.angles_deg}")
        for name in ("range", "exponent", "max_value"):
            _positive(origin, f"infrared.{name}", getattr(ir, name), 1e6)
        if not (_finite(ir.noise) and ir.noise >= 0):
            _fail(origin, "infrared.noise", f"must be >= 0, got {ir.noise!r}")
        if not _finite(ir.height):
            _fail(origin, "infrared.height", f"must be finite, got {ir.height!r}")
    tray = s.ball_on_tray
    if tray is not None:
        where = "ball_on_tray"
        if len(s.actuators) != 2 or any(a.pd is None for a in s.actuators):
            _fail(origin, "actuators", "ball_on_tray needs exactly two joints with pd gains")
        if not (s.plant.time_step > 0):
            _fail(origin, "plant.time_step", "ball_on_tray needs a discrete plant (> 0)")
        if s.target_interpolator is None:
            _fail(origin, "target_interpolator", "ball_on_tray tracks interpolated targets")
        _positive(origin, f"{where}.tray_radius", tray.tray_radius, 1e3)
        _positive(origin, f"{where}.ball_radius", tray.ball_radius, 1e3)
        if tray.pitch_axis_sign not in (1.0, -1.0):
            _fail(
                origin, f"{where}.pitch_axis_sign", f"must be 1 or -1, got {tray.pitch_axis_sign}"
            )
        b = tray.ball_start
        if len(b) != 2 or not (-tray.tray_radius < b[0] <= b[1] < tray.tray_radius):
            _fail(origin, f"{where}.ball_start", f"must be [low, high] on the tray, got {b}")
    elif s.target_interpolator is not None:
        _fail(origin, "target_interpolator", "is used with ball_on_tray")
    if not s.actions.clip and tray is None:
        _fail(origin, "actions.clip", "the rollout engine clips every box action (true)")
    if s.target_interpolator is not None:
        mode = s.target_interpolator.interpolation
        if mode not in INTERPOLATIONS:
            _fail(origin, "target_interpolator.interpolation",
                  f"{mode!r} is not one of {INTERPOLATIONS}")  # fmt: skip
    cam = s.camera
    if cam is not None:
        for name in ("width", "height"):
            value = getattr(cam, name)
            if not 16 <= value <= 4096:
                _fail(origin, f"camera.{name}", f"must be 16 to 4096 pixels, got {value}")
        if not (_finite(cam.fov_y) and 0 < cam.fov_y < math.pi):
            _fail(origin, "camera.fov_y", f"must be in (0, pi), got {cam.fov_y}")
        if not (_finite(cam.distance) and 0.2 < cam.distance <= 1e3):
            _fail(origin, "camera.distance", f"must be > 0.2 m, got {cam.distance}")
        if not (_finite(cam.pixel_noise) and cam.pixel_noise >= 0):
            _fail(origin, "camera.pixel_noise", f"must be >= 0, got {cam.pixel_noise}")
        if not (_finite(cam.glare_prob) and 0 <= cam.glare_prob <= 1):
            _fail(origin, "camera.glare_prob", f"must be in [0, 1], got {cam.glare_prob}")
    if s.grid is not None:
        _validate_grid(s.grid, origin)


def _validate_grid(g: GridSpec, origin: str) -> None:
    if not g.model_instance:
        _fail(origin, "grid.model_instance", "is empty")
    if len(g.joints) != 2:
        _fail(origin, "grid.joints", f"a grid task moves two joints, got {len(g.joints)}")
    _positive(origin, "grid.step_deg", g.step_deg, 360.0)
    points = 1.0
    for i, joint in enumerate(g.joints):
        where = f"grid.joints[{i}]"
        if not joint.joint:
            _fail(origin, f"{where}.joint", "is empty")
        r = joint.range_deg
        if len(r) != 2 or not all(_finite(v) for v in r) or not r[1] > r[0]:
            _fail(origin, f"{where}.range_deg", f"must be [first, last] with last > first, got {r}")
        points *= (r[1] - r[0]) / g.step_deg + 1
    if points > MAX_GRID_POINTS:
        _fail(origin, "grid", f"{points:.3g} grid points, more than {MAX_GRID_POINTS}")
    _positive(origin, "grid.edge_step_deg", g.edge_step_deg, 360.0)
    if g.step_deg / g.edge_step_deg > 1000:
        _fail(origin, "grid.edge_step_deg", f"{g.edge_step_deg} checks a move of "
              f"{g.step_deg} deg more than 1000 times")  # fmt: skip
    if not (g.touch.robot_body and g.touch.object_body):
        _fail(origin, "grid.touch", "needs robot_body and object_body")
    if not _finite(g.touch.distance):
        _fail(origin, "grid.touch.distance", f"must be finite, got {g.touch.distance}")
    if g.start_deg and (len(g.start_deg) != len(g.joints)
                        or not all(_finite(v) for v in g.start_deg)):  # fmt: skip
        _fail(origin, "grid.start_deg", f"need one finite angle per joint, got {g.start_deg}")


def _validate_actions(a: ActionSpec, n_act: int, origin: str) -> None:
    if a.kind not in ACTION_KINDS:
        _fail(origin, "actions.kind", f"{a.kind!r} is not one of {ACTION_KINDS}")
    if a.kind == "discrete":
        if not a.values:
            _fail(origin, "actions.values", "a discrete action set needs at least one action")
        for k, row in enumerate(a.values):
            if len(row) != n_act:
                _fail(
                    origin,
                    f"actions.values[{k}]",
                    f"has {len(row)} entries, expected {n_act} (one per actuator)",
                )
            if not all(_finite(v) for v in row):
                _fail(origin, f"actions.values[{k}]", f"must be finite, got {row}")
    else:
        for name in ("low", "high"):
            bound = getattr(a, name)
            if len(bound) != n_act:
                _fail(origin, f"actions.{name}", f"has {len(bound)} entries, expected {n_act}")
        if any(math.isnan(v) for v in a.low + a.high):
            _fail(origin, "actions", f"low {a.low} and high {a.high} must be numbers, not NaN")
        if any(lo > hi for lo, hi in zip(a.low, a.high, strict=True)):
            _fail(origin, "actions", f"low {a.low} exceeds high {a.high}")
    if not a.clip and a.kind != "box":
        _fail(origin, "actions.clip", "only a box action space is clipped")
    if a.names and (a.kind != "discrete" or len(a.names) != len(a.values)):
        _fail(origin, "actions.names", f"{len(a.names)} names for {len(a.values)} actions")
    if a.noise_std:
        if len(a.noise_std) != n_act:
            _fail(origin, "actions.noise_std", f"has {len(a.noise_std)} entries, expected {n_act}")
        if not all(_finite(v) and v >= 0 for v in a.noise_std):
            _fail(origin, "actions.noise_std", f"must be >= 0, got {a.noise_std}")
    if a.actuator_noise:
        if a.kind != "box":
            _fail(origin, "actions.actuator_noise", "needs a box action space")
        for k, c in enumerate(a.actuator_noise):
            where = f"actions.actuator_noise[{k}]"
            if not (_finite(c.weight) and c.weight > 0):
                _fail(origin, where, f"weight must be > 0, got {c.weight}")
            if not (_finite(c.mean) and _finite(c.std) and c.std >= 0):
                _fail(origin, where, f"mean must be finite and std >= 0, got {c.mean}, {c.std}")
        total = sum(c.weight for c in a.actuator_noise)
        if abs(total - 1.0) > 1e-9:
            _fail(origin, "actions.actuator_noise", f"weights sum to {total}, expected 1")
