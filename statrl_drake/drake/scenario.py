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
  rollout with :class:`~statrl_drake.drake.env.SimulationDiverged`.

Loading checks the YAML against the schema (unknown keys and values of the wrong type are
reported with their full path, inside Drake's own types too) and the values against each
other (sizes, ranges, enumerations); the checks that need the model (joint names, model
files) and the reward registry (the reward's name and parameters) run when the plant is
built (:func:`statrl_drake.drake.env.DrakeEnv`). Every error is a :class:`ScenarioError`
that names the file (:attr:`Scenario.origin`) and the field.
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


QUANTITIES = ("position", "velocity")
WRAPS = ("none", "zero_to_two_pi", "minus_pi_to_pi")
UNITS = ("rad", "deg", "m")
PLANT_KINDS = ("multibody", "mountain_car")
PD_DAMPINGS = ("controller", "joint")
ACTION_KINDS = ("discrete", "box")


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
    """A reward function from the registry of :mod:`statrl_drake.drake.tasks`."""

    name: str = ""
    params: dict[str, float] = field(default_factory=dict)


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
        """Check the values against each other; raise :class:`ScenarioError` naming the field."""
        _validate(self, origin)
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
        if key not in hints:
            known = ", ".join(hints)
            raise ScenarioError(f"{origin}: unknown field {path!r} (known here: {known})")
        _check_keys(value, hints[key], path, origin)


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Load and validate ``systems/<task>.yaml``.

    A bare task name (``"cartpole"``) is looked up in :func:`systems_dir`.

    Raises
    ------
    ScenarioError
        For a missing file, YAML that does not fit the schema, or inconsistent values; the
        message names the file and the field.
    """
    p = Path(path)
    if not p.suffix and not p.exists():
        p = systems_dir() / f"{p.name}.yaml"
    if not p.is_file():
        raise ScenarioError(f"scenario file {str(path)!r} does not exist")
    origin = str(p)
    text = p.read_text()
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ScenarioError(f"{origin}: not valid YAML: {err}") from err
    if raw is None:
        raise ScenarioError(f"{origin}: the file is empty; a scenario is a YAML mapping")
    _check_keys(raw, Scenario, "", origin)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except (RuntimeError, ValueError, TypeError) as err:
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
    if s.plant.kind == "multibody" and s.plant.time_step > 0:
        steps = s.control_period / s.plant.time_step
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            _fail(
                origin,
                "control_period",
                f"{s.control_period} is not a multiple of plant.time_step {s.plant.time_step}",
            )
    if int(s.horizon) != s.horizon or s.horizon < 1:
        _fail(origin, "horizon", f"must be a positive integer, got {s.horizon}")
    if not s.actuators:
        _fail(origin, "actuators", "at least one actuated joint is needed")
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
    if not s.observation:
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
    _validate_actions(s.actions, len(s.actuators), origin)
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
    if not s.reward.name:
        _fail(origin, "reward.name", "is empty")
    if s.simulator.max_step_size <= 0 or s.simulator.accuracy <= 0:
        _fail(origin, "simulator", "max_step_size and accuracy must be positive")
    _validate_limits(s.limits, origin)


def _validate_limits(limits: Limits, origin: str) -> None:
    steps = limits.max_steps_per_period
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        _fail(origin, "limits.max_steps_per_period", f"must be an integer >= 1, got {steps!r}")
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
    if plant.kind == "multibody":
        if not plant.directives:
            _fail(origin, "plant.directives", "a multibody plant needs model directives")
        packages = package_map()
        for i, directive in enumerate(plant.directives):
            if directive.add_model is not None:
                try:
                    resolve_model_file(directive.add_model.file, packages)
                except FileNotFoundError as err:
                    _fail(origin, f"plant.directives[{i}].add_model.file", str(err))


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
        if any(lo > hi for lo, hi in zip(a.low, a.high, strict=True)):
            _fail(origin, "actions", f"low {a.low} exceeds high {a.high}")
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
