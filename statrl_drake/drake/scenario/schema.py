"""The scenario schema: the typed dataclasses a scenario file is loaded into, and the checks
of their values against each other (sizes, ranges, enumerations, the sections a task needs
together). The optional task sections are in :mod:`~statrl_drake.drake.scenario.sections`.
"""

import copy
import math
from dataclasses import dataclass, field

from pydrake.multibody.parsing import ModelDirective
from pydrake.systems.analysis import SimulatorConfig

from statrl_drake.drake.scenario.checks import (
    ACTION_KINDS,
    MAX_HORIZON,
    MAX_STEPS_PER_PERIOD,
    PD_DAMPINGS,
    PLANT_KINDS,
    QUANTITIES,
    UNITS,
    WRAPS,
    fail,
    finite,
)
from statrl_drake.drake.scenario.files import package_map, resolve_model_file
from statrl_drake.drake.scenario.sections import (
    ArenaSpec,
    BallOnTraySpec,
    CameraSpec,
    DifferentialDriveSpec,
    GridSpec,
    InfraredSpec,
    PlanarJointSpec,
    TargetInterpolatorSpec,
)

__all__ = [
    "ActionSpec",
    "Actuator",
    "HeldJoint",
    "JointInitial",
    "Limits",
    "NoiseComponent",
    "ObservationEntry",
    "PdGains",
    "PlantSpec",
    "RewardSpec",
    "Scenario",
    "StateBound",
]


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

    def loaded_from(self, origin: str) -> "Scenario":
        """Record ``origin``, the file this scenario comes from, as what its errors name
        (:attr:`origin`); returns the scenario itself."""
        self._origin = origin
        return self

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


# ------------------------------------------------------------- validation
def _validate(s: Scenario, origin: str) -> None:
    _validate_plant(s.plant, origin)
    if not (finite(s.control_period) and s.control_period > 0):
        fail(origin, "control_period", f"must be a positive duration, got {s.control_period}")
    if s.plant.kind == "multibody" and s.plant.time_step > 0 and not s.kinematic:
        steps = s.control_period / s.plant.time_step
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            fail(
                origin,
                "control_period",
                f"{s.control_period} is not a multiple of plant.time_step {s.plant.time_step}",
            )
        if steps > MAX_STEPS_PER_PERIOD:
            fail(origin, "plant.time_step", f"{steps:.3g} plant steps per control period, "
                  f"more than {MAX_STEPS_PER_PERIOD}")  # fmt: skip
    if isinstance(s.horizon, bool) or int(s.horizon) != s.horizon or s.horizon < 1:
        fail(origin, "horizon", f"must be a positive integer, got {s.horizon}")
    if s.horizon > MAX_HORIZON:
        fail(origin, "horizon", f"{s.horizon} control steps, more than the maximum {MAX_HORIZON}")
    if s.gamma is not None and not (finite(s.gamma) and 0 <= s.gamma < 1):
        fail(origin, "gamma", f"must be in [0, 1), got {s.gamma}")
    _validate_sections(s, origin)
    if s.kinematic:
        for name in ("actuators", "held_joints", "observation", "initial_state"):
            if getattr(s, name):
                fail(origin, name, f"a kinematic task ({_kinematic_section(s)}) has none")
    elif not s.actuators:
        fail(origin, "actuators", "at least one actuated joint is needed")
    _validate_joint_entries(s, origin)
    if s.observation_section is not None and s.observation:
        fail(origin, "observation", f"the observation comes from {s.observation_section}")
    if not s.observation and s.observation_section is None:
        fail(origin, "observation", "at least one observed quantity is needed")
    for i, obs in enumerate(s.observation):
        where = f"observation[{i}]"
        _check_joint_quantity(obs, where, origin)
        if obs.units not in UNITS:
            fail(origin, f"{where}.units", f"{obs.units!r} is not one of {UNITS}")
        if obs.wrap not in WRAPS:
            fail(origin, f"{where}.wrap", f"{obs.wrap!r} is not one of {WRAPS}")
        if obs.wrap != "none" and (obs.quantity != "position" or obs.units == "m"):
            fail(origin, f"{where}.wrap", "only angle positions can be wrapped")
        if obs.bounds and (
            len(obs.bounds) != 2
            or not all(finite(v) for v in obs.bounds)
            or obs.bounds[0] >= obs.bounds[1]
        ):
            fail(
                origin, f"{where}.bounds", f"must be [low, high] with low < high, got {obs.bounds}"
            )
    if s.grid is None:
        n_commands = 2 if s.differential_drive is not None else len(s.actuators)
        _validate_actions(s.actions, n_commands, origin)
    for i, init in enumerate(s.initial_state):
        for name in ("position", "velocity"):
            lo_hi = getattr(init, name)
            where = f"initial_state[{i}].{name}"
            if len(lo_hi) != 2 or not all(finite(v) for v in lo_hi):
                fail(origin, where, f"must be [low, high] (two finite numbers), got {lo_hi}")
            if lo_hi[0] > lo_hi[1]:
                fail(origin, where, f"low {lo_hi[0]} is above high {lo_hi[1]}")
        if not init.joint:
            fail(origin, f"initial_state[{i}].joint", "is empty")
    _validate_reward(s, origin)
    _validate_simulator(s.simulator, origin)
    _validate_limits(s.limits, origin)


def _check_joint_quantity(entry: ObservationEntry | StateBound, where: str, origin: str) -> None:
    """An entry naming one coordinate: a joint and ``position`` or ``velocity``."""
    if not entry.joint:
        fail(origin, f"{where}.joint", "is empty")
    if entry.quantity not in QUANTITIES:
        fail(origin, f"{where}.quantity", f"{entry.quantity!r} is not one of {QUANTITIES}")


def _kinematic_section(s: Scenario) -> str:
    return "differential_drive" if s.differential_drive is not None else "grid"


def _validate_joint_entries(s: Scenario, origin: str) -> None:
    seen: set[str] = set()
    for i, act in enumerate(s.actuators):
        if not act.joint:
            fail(origin, f"actuators[{i}].joint", "is empty")
        if act.joint in seen:
            fail(origin, f"actuators[{i}].joint", f"{act.joint!r} is listed twice")
        seen.add(act.joint)
        if act.pd is not None:
            for gain in ("kp", "kd"):
                value = getattr(act.pd, gain)
                if not (finite(value) and value >= 0):
                    fail(origin, f"actuators[{i}].pd.{gain}", f"must be >= 0, got {value}")
    for i, held in enumerate(s.held_joints):
        where = f"held_joints[{i}]"
        if not held.joint:
            fail(origin, f"{where}.joint", "is empty")
        if held.joint in seen:
            fail(origin, f"{where}.joint", f"{held.joint!r} is already an actuator or held")
        seen.add(held.joint)
        if not finite(held.target):
            fail(origin, f"{where}.target", f"must be finite, got {held.target}")
        for gain in ("kp", "kd"):
            value = getattr(held.pd, gain)
            if not (finite(value) and value >= 0):
                fail(origin, f"{where}.pd.{gain}", f"must be >= 0, got {value}")
    for i, act in enumerate(s.actuators):
        if act.joint in s.plant.fixed_joints:
            fail(origin, f"actuators[{i}].joint", f"{act.joint!r} is in plant.fixed_joints")
    for i, held in enumerate(s.held_joints):
        if held.joint in s.plant.fixed_joints:
            fail(origin, f"held_joints[{i}].joint", f"{held.joint!r} is in plant.fixed_joints")
    if s.held_joints and s.plant.kind != "multibody":
        fail(origin, "held_joints", "only a multibody plant has joints to hold")


def _validate_reward(s: Scenario, origin: str) -> None:
    if s.grid is not None:
        return  # the grid task's reward is its touch section
    if not s.reward.name:
        fail(origin, "reward.name", "is empty")
    n_obs = len(s.observation) if s.observation_section is None else None
    for key, value in s.reward.params.items():
        where = f"reward.params.{key}"
        if not finite(value):
            fail(origin, where, f"must be a finite number, got {value!r}")
        if key.endswith("_index") and n_obs is not None:
            if value != int(value) or not 0 <= value < n_obs:
                fail(origin, where, f"{value!r} is not an index of the observation "
                      f"({n_obs} entries: 0 to {n_obs - 1})")  # fmt: skip


def _validate_simulator(sim: SimulatorConfig, origin: str) -> None:
    from pydrake.systems.analysis import GetIntegrationSchemes

    schemes = tuple(GetIntegrationSchemes())
    if sim.integration_scheme not in schemes:
        fail(origin, "simulator.integration_scheme",
              f"{sim.integration_scheme!r} is not one of {schemes}")  # fmt: skip
    for name in ("max_step_size", "accuracy"):
        value = getattr(sim, name)
        if not (finite(value) and value > 0):
            fail(origin, f"simulator.{name}", f"must be a positive number, got {value}")
    if not (finite(sim.target_realtime_rate) and sim.target_realtime_rate >= 0):
        fail(origin, "simulator.target_realtime_rate",
              f"must be >= 0, got {sim.target_realtime_rate}")  # fmt: skip


def _validate_limits(limits: Limits, origin: str) -> None:
    steps = limits.max_steps_per_period
    if (
        isinstance(steps, bool)
        or not isinstance(steps, int)
        or not 1 <= steps <= MAX_STEPS_PER_PERIOD
    ):
        fail(origin, "limits.max_steps_per_period",
              f"must be an integer in [1, {MAX_STEPS_PER_PERIOD}], got {steps!r}")  # fmt: skip
    for i, bound in enumerate(limits.state_bounds):
        where = f"limits.state_bounds[{i}]"
        _check_joint_quantity(bound, where, origin)
        b = bound.bounds
        if len(b) != 2 or any(math.isnan(v) for v in b) or not b[0] < b[1]:
            fail(origin, f"{where}.bounds", f"must be [low, high] with low < high, got {b}")


def _validate_plant(plant: PlantSpec, origin: str) -> None:
    if plant.kind not in PLANT_KINDS:
        fail(origin, "plant.kind", f"{plant.kind!r} is not one of {PLANT_KINDS}")
    if len(plant.gravity) != 3 or not all(finite(g) for g in plant.gravity):
        fail(origin, "plant.gravity", f"must be 3 finite numbers, got {plant.gravity}")
    if not (finite(plant.time_step) and plant.time_step >= 0):
        fail(origin, "plant.time_step", f"must be >= 0, got {plant.time_step}")
    for joint, position in plant.fixed_joints.items():
        if not finite(position):
            fail(origin, f"plant.fixed_joints.{joint}", f"must be finite, got {position}")
    if plant.fixed_joints and plant.kind != "multibody":
        fail(origin, "plant.fixed_joints", "only a multibody plant has joints to fix")
    if plant.pd_damping not in PD_DAMPINGS:
        fail(origin, "plant.pd_damping", f"{plant.pd_damping!r} is not one of {PD_DAMPINGS}")
    for joint, damping in plant.joint_damping.items():
        if not (finite(damping) and damping >= 0):
            fail(origin, f"plant.joint_damping.{joint}", f"must be >= 0, got {damping}")
    if plant.kind != "multibody" and (plant.planar_joints or plant.arena is not None):
        fail(origin, "plant", "planar_joints and arena need a multibody plant")
    names = [j.name for j in plant.planar_joints]
    for i, joint in enumerate(plant.planar_joints):
        if not joint.name or not joint.body:
            fail(origin, f"plant.planar_joints[{i}]", "needs a name and a body")
        if names.count(joint.name) > 1:
            fail(origin, f"plant.planar_joints[{i}].name", f"{joint.name!r} is listed twice")
    if plant.arena is not None:
        plant.arena.check(origin)
    if plant.kind == "multibody":
        if not plant.directives:
            fail(origin, "plant.directives", "a multibody plant needs model directives")
        packages = package_map()
        kinds = ("add_model", "add_model_instance", "add_frame", "add_weld",
                 "add_collision_filter_group", "add_directives")  # fmt: skip
        for i, directive in enumerate(plant.directives):
            given = [k for k in kinds if getattr(directive, k) is not None]
            if len(given) != 1:
                # Drake's ProcessModelDirectives crashes the process on an empty directive.
                fail(origin, f"plant.directives[{i}]", f"needs exactly one of {kinds}, got {given}")
            if directive.add_model is not None:
                try:
                    resolve_model_file(directive.add_model.file, packages)
                except FileNotFoundError as err:
                    fail(origin, f"plant.directives[{i}].add_model.file", str(err))


def positive(origin: str, where: str, value, upper: float = math.inf) -> None:
    if not (finite(value) and 0 < value <= upper):
        bound = "" if upper == math.inf else f" and at most {upper:g}"
        fail(origin, where, f"must be a positive number{bound}, got {value!r}")


def _validate_sections(s: Scenario, origin: str) -> None:
    """The optional sections: each one's values, and the sections a task needs together."""
    kinds = [n for n in ("differential_drive", "ball_on_tray", "grid") if getattr(s, n)]
    if len(kinds) > 1:
        fail(origin, kinds[1], f"a scenario is one task; it already has {kinds[0]}")
    drive = s.differential_drive
    if drive is not None:
        if s.infrared is None:
            fail(origin, "infrared", "a differential_drive robot observes its infrared sensors")
        if s.plant.arena is None:
            fail(origin, "plant.arena", "a differential_drive robot moves in an arena")
        if drive.joint not in [j.name for j in s.plant.planar_joints]:
            fail(origin, "differential_drive.joint",
                 f"{drive.joint!r} is not in plant.planar_joints")  # fmt: skip
        drive.check(origin)
        if s.actions.kind != "discrete":
            fail(origin, "actions.kind", "a differential_drive robot has discrete actions")
    elif s.infrared is not None:
        fail(origin, "infrared", "infrared sensors sit on a differential_drive robot")
    if s.infrared is not None:
        s.infrared.check(origin)
    tray = s.ball_on_tray
    if tray is not None:
        if len(s.actuators) != 2 or any(a.pd is None for a in s.actuators):
            fail(origin, "actuators", "ball_on_tray needs exactly two joints with pd gains")
        if not (s.plant.time_step > 0):
            fail(origin, "plant.time_step", "ball_on_tray needs a discrete plant (> 0)")
        if s.target_interpolator is None:
            fail(origin, "target_interpolator", "ball_on_tray tracks interpolated targets")
        tray.check(origin)
    elif s.target_interpolator is not None:
        fail(origin, "target_interpolator", "is used with ball_on_tray")
    if not s.actions.clip and tray is None:
        fail(origin, "actions.clip", "the rollout engine clips every box action (true)")
    for section in (s.target_interpolator, s.camera, s.grid):
        if section is not None:
            section.check(origin)


def _validate_actions(a: ActionSpec, n_act: int, origin: str) -> None:
    if a.kind not in ACTION_KINDS:
        fail(origin, "actions.kind", f"{a.kind!r} is not one of {ACTION_KINDS}")
    if a.kind == "discrete":
        if not a.values:
            fail(origin, "actions.values", "a discrete action set needs at least one action")
        for k, row in enumerate(a.values):
            if len(row) != n_act:
                fail(
                    origin,
                    f"actions.values[{k}]",
                    f"has {len(row)} entries, expected {n_act} (one per actuator)",
                )
            if not all(finite(v) for v in row):
                fail(origin, f"actions.values[{k}]", f"must be finite, got {row}")
    else:
        for name in ("low", "high"):
            bound = getattr(a, name)
            if len(bound) != n_act:
                fail(origin, f"actions.{name}", f"has {len(bound)} entries, expected {n_act}")
        if any(math.isnan(v) for v in a.low + a.high):
            fail(origin, "actions", f"low {a.low} and high {a.high} must be numbers, not NaN")
        if any(lo > hi for lo, hi in zip(a.low, a.high, strict=True)):
            fail(origin, "actions", f"low {a.low} exceeds high {a.high}")
    if not a.clip and a.kind != "box":
        fail(origin, "actions.clip", "only a box action space is clipped")
    if a.names and (a.kind != "discrete" or len(a.names) != len(a.values)):
        fail(origin, "actions.names", f"{len(a.names)} names for {len(a.values)} actions")
    if a.noise_std:
        if len(a.noise_std) != n_act:
            fail(origin, "actions.noise_std", f"has {len(a.noise_std)} entries, expected {n_act}")
        if not all(finite(v) and v >= 0 for v in a.noise_std):
            fail(origin, "actions.noise_std", f"must be >= 0, got {a.noise_std}")
    if a.actuator_noise:
        if a.kind != "box":
            fail(origin, "actions.actuator_noise", "needs a box action space")
        for k, c in enumerate(a.actuator_noise):
            where = f"actions.actuator_noise[{k}]"
            if not (finite(c.weight) and c.weight > 0):
                fail(origin, where, f"weight must be > 0, got {c.weight}")
            if not (finite(c.mean) and finite(c.std) and c.std >= 0):
                fail(origin, where, f"mean must be finite and std >= 0, got {c.mean}, {c.std}")
        total = sum(c.weight for c in a.actuator_noise)
        if abs(total - 1.0) > 1e-9:
            fail(origin, "actions.actuator_noise", f"weights sum to {total}, expected 1")
