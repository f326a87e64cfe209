"""A scenario's plant: built into a diagram, with its state layout, observation map and limits.

:func:`add_plant` adds the simulated system of ``systems/<task>.yaml`` to a
``DiagramBuilder`` (a MultibodyPlant from the model directives, or the book's mountain-car
difference equation) and returns a :class:`PlantHandle`: the system, its state and
actuation ports, where each 1-dof joint sits in ``x = [q; v]``, and the actuation layout
that :func:`~statrl_drake.drake.systems.add_actuation` turns into PD control. Around it:
the scenario's observation map (:func:`make_observer`), its state limits
(:class:`StateBounds`) and its reward (:func:`scenario_reward`), each checked against the
plant's joints.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.geometry import Box, Cylinder
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import ModelDirectives, Parser, ProcessModelDirectives
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import BodyIndex, PlanarJoint, PrismaticJoint, RevoluteJoint
from pydrake.systems.framework import DiagramBuilder, OutputPort

from statrl_drake.drake.rewards import REWARDS, get_reward
from statrl_drake.drake.scenario import ArenaSpec, Scenario, ScenarioError, package_map
from statrl_drake.drake.systems import ActuationLayout, MountainCarSystem, Observer
from statrl_drake.envs.classic import MountainCarParams

__all__ = [
    "PlantHandle",
    "StateBounds",
    "add_arena",
    "add_plant",
    "make_observer",
    "populate_plant",
    "scenario_reward",
]


@dataclass
class PlantHandle:
    """The simulated system of a scenario and how to read and set its state.

    ``x = [q; v]``; ``position_index[j]`` and ``velocity_index[j]`` index the state vector for
    the 1-dof joint ``j``.
    """

    system: object
    state_port: OutputPort
    actuation_port: object
    n_positions: int
    n_velocities: int
    position_index: dict[str, int]
    velocity_index: dict[str, int]
    default_state: np.ndarray
    plant: MultibodyPlant | None = None
    scene_graph: object = None
    layout: ActuationLayout | None = None

    @property
    def n_state(self) -> int:
        return self.n_positions + self.n_velocities

    @property
    def state_names(self) -> tuple[str, ...]:
        names = [""] * self.n_state
        for joint, i in self.position_index.items():
            names[i] = f"{joint}_q"
        for joint, i in self.velocity_index.items():
            names[i] = f"{joint}_v"
        return tuple(n or f"x{i}" for i, n in enumerate(names))

    def set_state(self, root_context, x: np.ndarray) -> None:
        if self.plant is not None:
            self.plant.SetPositionsAndVelocities(
                self.plant.GetMyMutableContextFromRoot(root_context), x
            )
        else:
            self.system.set_state(root_context, float(x[0]), float(x[1]))

    def get_state(self, root_context) -> np.ndarray:
        return np.array(self.state_port.Eval(self.system.GetMyContextFromRoot(root_context)))


def populate_plant(plant: MultibodyPlant, s: Scenario, parser: Parser | None = None) -> None:
    """Add the scenario's models (``plant.directives``), planar joints and arena to an
    unfinalised ``plant`` and set its gravity (e.g. a ``RobotDiagramBuilder``'s plant, whose
    ``parser`` is given)."""
    parser = Parser(plant) if parser is None else parser
    parser.package_map().AddMap(package_map())
    # A model's warnings are errors: Drake would otherwise replace an invalid mass or inertia
    # by a default one and go on with a warning.
    parser.SetStrictParsing()
    try:
        ProcessModelDirectives(ModelDirectives(directives=s.plant.directives), parser)
    except Exception as err:  # noqa: BLE001 - Drake's parser raises several kinds
        raise ScenarioError(f"{s.origin}: plant.directives: {err}") from err
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(s.plant.gravity, dtype=float))
    for i, spec in enumerate(s.plant.planar_joints):
        if not plant.HasBodyNamed(spec.body):
            raise ScenarioError(
                f"{s.origin}: plant.planar_joints[{i}].body: no body {spec.body!r} in the model"
            )
        try:
            body = plant.GetBodyByName(spec.body)
            plant.AddJoint(
                PlanarJoint(spec.name, plant.world_frame(), body.body_frame(), np.zeros(3))
            )
        except RuntimeError as err:
            raise ScenarioError(f"{s.origin}: plant.planar_joints[{i}]: {err}") from err
    if s.plant.arena is not None:
        add_arena(plant, s.plant.arena)


def add_arena(plant: MultibodyPlant, a: ArenaSpec) -> None:
    """Register the arena's four walls, its obstacles (collision and visual geometry, friction
    0.5) and a visual floor on the world body of ``plant``."""
    world = plant.world_body()
    friction = CoulombFriction(0.5, 0.5)
    h = a.wall_height
    lx, ly, t = a.size[0], a.size[1], a.wall_thickness
    walls = [
        ((0.0, ly / 2 + t / 2), (lx + 2 * t, t)),
        ((0.0, -ly / 2 - t / 2), (lx + 2 * t, t)),
        ((lx / 2 + t / 2, 0.0), (t, ly)),
        ((-lx / 2 - t / 2, 0.0), (t, ly)),
    ]
    grey, dark = np.array([0.55, 0.55, 0.58, 1.0]), np.array([0.25, 0.25, 0.3, 1.0])
    for k, ((x, y), (sx, sy)) in enumerate(walls):
        pose = RigidTransform([x, y, h / 2])
        shape = Box(sx, sy, h)
        plant.RegisterCollisionGeometry(world, pose, shape, f"wall_{k}", friction)
        plant.RegisterVisualGeometry(world, pose, shape, f"wall_{k}_visual", grey)
    for k, ob in enumerate(a.obstacles):
        pose = RigidTransform(
            RollPitchYaw(0.0, 0.0, math.radians(ob.yaw_deg)),
            [ob.center[0], ob.center[1], h / 2],
        )
        shape = Box(ob.size[0], ob.size[1], h) if ob.shape == "box" else Cylinder(ob.size[0], h)
        plant.RegisterCollisionGeometry(world, pose, shape, f"obstacle_{k}", friction)
        plant.RegisterVisualGeometry(world, pose, shape, f"obstacle_{k}_visual", dark)
    floor = RigidTransform([0.0, 0.0, -0.0025])
    plant.RegisterVisualGeometry(
        world, floor, Box(lx + 2 * t, ly + 2 * t, 0.005), "floor", np.array([0.93, 0.92, 0.88, 1.0])
    )


def check_inertias(plant: MultibodyPlant, origin: str) -> None:
    """Every body's mass and inertia, read off the finalised ``plant``: finite and physically
    valid, and a positive mass for every body that moves (a body welded to the world may be
    massless). A ``ScenarioError`` names the body and its model file's URDF value."""
    for i in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        mass = body.default_mass()
        inertia = body.default_spatial_inertia()
        moves = not plant.IsAnchored(body)
        where = f"{origin}: plant.directives: body {body.name()!r}"
        if not (math.isfinite(mass) and mass >= 0) or (moves and mass <= 0):
            need = "a positive mass (it moves)" if moves else "a mass >= 0"
            raise ScenarioError(f"{where} has mass {mass}; it needs {need}")
        if not inertia.IsPhysicallyValid():
            raise ScenarioError(
                f"{where}: its inertia is not physically valid (a negative or non-finite moment, "
                f"or moments that break the triangle inequality): {inertia}"
            )


def _add_multibody(builder: DiagramBuilder, s: Scenario) -> PlantHandle:
    config = MultibodyPlantConfig(
        time_step=s.plant.time_step, use_sampled_output_ports=s.plant.use_sampled_output_ports
    )
    plant, scene_graph = AddMultibodyPlant(config, builder)
    populate_plant(plant, s)
    joints = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        joints[joint.name()] = joint
    one_dof = sorted(
        n for n, j in joints.items() if j.num_positions() == 1 and j.num_velocities() == 1
    )
    for name, position in s.plant.fixed_joints.items():
        if name not in one_dof:
            raise ScenarioError(
                f"{s.origin}: plant.fixed_joints.{name}: not a 1-dof joint of the model "
                f"(1-dof joints: {one_dof})"
            )
        _weld_joint(plant, joints.pop(name), float(position), f"{s.origin}: plant.fixed_joints")
        one_dof.remove(name)

    def lookup(name: str, where: str):
        if name in s.plant.fixed_joints:
            raise ScenarioError(f"{s.origin}: {where}: joint {name!r} is in plant.fixed_joints")
        if name not in joints:
            raise ScenarioError(
                f"{s.origin}: {where}: unknown joint {name!r} (1-dof joints: {one_dof})"
            )
        if name not in one_dof:
            raise ScenarioError(f"{s.origin}: {where}: joint {name!r} is not a 1-dof joint")
        return joints[name]

    for name, damping in s.plant.joint_damping.items():
        lookup(name, f"plant.joint_damping.{name}").set_default_damping(float(damping))
    actuator_of = {}
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        actuator_of[actuator.joint().name()] = actuator
    for i, act in enumerate(s.actuators):
        joint = lookup(act.joint, f"actuators[{i}].joint")
        if act.joint not in actuator_of:
            actuator_of[act.joint] = plant.AddJointActuator(f"{act.joint}_actuator", joint)
    for i, held in enumerate(s.held_joints):
        joint = lookup(held.joint, f"held_joints[{i}].joint")
        if held.joint not in actuator_of:
            actuator_of[held.joint] = plant.AddJointActuator(f"{held.joint}_actuator", joint)
    damping_in_joint = s.plant.pd_damping == "joint"
    if damping_in_joint:
        pd_joints = [(a.joint, a.pd.kd) for a in s.actuators if a.pd is not None]
        for name, kd in pd_joints + [(h.joint, h.pd.kd) for h in s.held_joints]:
            joint = joints[name]
            joint.set_default_damping(joint.default_damping() + float(kd))
    plant.Finalize()
    check_inertias(plant, s.origin)
    nq, nv = plant.num_positions(), plant.num_velocities()
    pos = {n: joints[n].position_start() for n in one_dof}
    vel = {n: nq + joints[n].velocity_start() for n in one_dof}
    context = plant.CreateDefaultContext()
    handle = PlantHandle(
        system=plant,
        state_port=plant.get_state_output_port(),
        actuation_port=plant.get_actuation_input_port(),
        n_positions=nq,
        n_velocities=nv,
        position_index=pos,
        velocity_index=vel,
        default_state=np.array(plant.GetPositionsAndVelocities(context)),
        plant=plant,
        scene_graph=scene_graph,
    )
    layout = ActuationLayout(
        actuation_index=np.array(
            [actuator_of[a.joint].input_start() for a in s.actuators], dtype=np.int64
        ),
        position_index=np.array([pos[a.joint] for a in s.actuators], dtype=np.int64),
        velocity_index=np.array([vel[a.joint] for a in s.actuators], dtype=np.int64),
        kp=np.array([np.nan if a.pd is None else a.pd.kp for a in s.actuators]),
        # With pd_damping: joint the -kd v term is the joint's damping, not the command path's.
        kd=np.array(
            [np.nan if a.pd is None else 0.0 if damping_in_joint else a.pd.kd for a in s.actuators]
        ),
        n_actuation=plant.num_actuated_dofs(),
        held_actuation_index=np.array(
            [actuator_of[h.joint].input_start() for h in s.held_joints], dtype=np.int64
        ),
        held_position_index=np.array([pos[h.joint] for h in s.held_joints], dtype=np.int64),
        held_velocity_index=np.array([vel[h.joint] for h in s.held_joints], dtype=np.int64),
        held_kp=np.array([h.pd.kp for h in s.held_joints], dtype=float),
        held_kd=np.array(
            [0.0 if damping_in_joint else h.pd.kd for h in s.held_joints], dtype=float
        ),
        held_target=np.array([h.target for h in s.held_joints], dtype=float),
    )
    handle.layout = layout
    return handle


def _weld_joint(plant: MultibodyPlant, joint, position: float, where: str) -> None:
    """Replace a revolute or prismatic ``joint`` by a weld of its frames at ``position``."""
    if isinstance(joint, RevoluteJoint):
        X_FM = RigidTransform(RotationMatrix(AngleAxis(position, joint.revolute_axis())))
    elif isinstance(joint, PrismaticJoint):
        X_FM = RigidTransform(position * joint.translation_axis())
    else:
        raise ScenarioError(
            f"{where}: {joint.name()!r} is a {type(joint).__name__}; only "
            f"revolute and prismatic joints can be fixed"
        )
    for index in plant.GetJointActuatorIndices():
        if plant.get_joint_actuator(index).joint().index() == joint.index():
            plant.RemoveJointActuator(plant.get_joint_actuator(index))
    parent, child = joint.frame_on_parent(), joint.frame_on_child()
    plant.RemoveJoint(joint)
    plant.WeldFrames(parent, child, X_FM)


def _add_mountain_car(builder: DiagramBuilder, s: Scenario) -> PlantHandle:
    fields = set(MountainCarParams.__dataclass_fields__) - {"dt", "forces"}
    unknown = set(s.plant.params) - fields
    if unknown:
        raise ScenarioError(
            f"{s.origin}: plant.params: unknown {sorted(unknown)}; known {sorted(fields)}"
        )
    try:
        params = MountainCarParams(dt=s.control_period, **s.plant.params)
    except (TypeError, ValueError) as err:
        raise ScenarioError(f"{s.origin}: plant.params: {err}") from err
    car = builder.AddNamedSystem("mountain_car", MountainCarSystem(params, s.control_period))
    name = MountainCarSystem.coordinate
    for i, act in enumerate(s.actuators):
        if act.joint != name:
            raise ScenarioError(
                f"{s.origin}: actuators[{i}].joint: unknown joint {act.joint!r} (the mountain car "
                f"has one coordinate, {name!r})"
            )
        if act.pd is not None:
            raise ScenarioError(f"{s.origin}: actuators[{i}].pd: the mountain car takes a force")
    handle = PlantHandle(
        system=car,
        state_port=car.GetOutputPort("state"),
        actuation_port=car.GetInputPort("force"),
        n_positions=1,
        n_velocities=1,
        position_index={name: 0},
        velocity_index={name: 1},
        default_state=np.zeros(2),
    )
    handle.layout = ActuationLayout(
        actuation_index=np.array([0]),
        position_index=np.array([0]),
        velocity_index=np.array([1]),
        kp=np.array([np.nan]),
        kd=np.array([np.nan]),
        n_actuation=1,
    )
    return handle


def add_plant(builder: DiagramBuilder, scenario: Scenario) -> PlantHandle:
    """Add the scenario's plant to ``builder``; joint names are checked here."""
    if scenario.plant.kind == "multibody":
        handle = _add_multibody(builder, scenario)
    else:
        handle = _add_mountain_car(builder, scenario)
    _check_joint_references(scenario, handle)
    return handle


def _check_joint_references(s: Scenario, handle: PlantHandle) -> None:
    known = sorted(handle.position_index)
    sections = {
        "observation": s.observation,
        "initial_state": s.initial_state,
        "limits.state_bounds": s.limits.state_bounds,
    }
    for section, entries in sections.items():
        for i, entry in enumerate(entries):
            if entry.joint not in handle.position_index:
                raise ScenarioError(
                    f"{s.origin}: {section}[{i}].joint: unknown joint {entry.joint!r} "
                    f"(1-dof joints: {known})"
                )


def scenario_reward(s: Scenario) -> Callable:
    """The scenario's reward function, its name and parameters checked against the registry."""
    spec = s.reward
    if spec.name not in REWARDS:
        raise ScenarioError(
            f"{s.origin}: reward.name: unknown reward {spec.name!r}; registered: {sorted(REWARDS)}"
        )
    try:
        inspect.signature(REWARDS[spec.name]).bind(None, **spec.params)
    except TypeError as err:
        raise ScenarioError(
            f"{s.origin}: reward.params do not fit reward.name {spec.name!r}: {err}"
        ) from err
    return get_reward(spec.name, spec.params)


def make_observer(s: Scenario, handle: PlantHandle) -> Observer:
    """The scenario's observation map over the plant state of ``handle``.

    A scenario whose observation comes from a section (``infrared``, ``ball_on_tray``,
    ``grid``) has none here: a ``ScenarioError`` names the task that computes it."""
    if s.observation_section is not None:
        task = s.task or s.name
        raise ScenarioError(
            f"{s.origin}: its observation comes from {s.observation_section}, which the "
            f"rollout engine does not compute; run it as its task (make_env({task!r}))"
        )
    index, scale, wrap, limits = [], [], [], []
    for entry in s.observation:
        limits.append(entry.bounds if entry.bounds else [-np.inf, np.inf])
        lookup = handle.position_index if entry.quantity == "position" else handle.velocity_index
        index.append(lookup[entry.joint])
        scale.append(180.0 / math.pi if entry.units == "deg" else 1.0)
        wrap.append(entry.wrap)
    return Observer(
        np.array(index, dtype=np.int64), np.array(scale), tuple(wrap), np.array(limits, dtype=float)
    )


@dataclass(frozen=True)
class StateBounds:
    """The scenario's ``limits.state_bounds`` as index and range arrays over ``[q; v]``."""

    index: np.ndarray
    low: np.ndarray
    high: np.ndarray
    names: tuple[str, ...]

    @classmethod
    def of(cls, s: Scenario, handle: PlantHandle) -> StateBounds:
        entries = s.limits.state_bounds
        index = [
            (handle.position_index if b.quantity == "position" else handle.velocity_index)[b.joint]
            for b in entries
        ]
        return cls(
            np.array(index, dtype=np.int64),
            np.array([b.bounds[0] for b in entries], dtype=float),
            np.array([b.bounds[1] for b in entries], dtype=float),
            tuple(f"{b.joint} {b.quantity}" for b in entries),
        )

    def first_violation(self, x: np.ndarray) -> tuple[int, str] | None:
        """``(row, description)`` of the first row of states ``(K, nx)`` outside the bounds."""
        if not self.names:
            return None
        values = x[:, self.index]
        outside = (values < self.low) | (values > self.high)
        if not outside.any():
            return None
        row, k = (int(i) for i in np.argwhere(outside)[0])
        return row, (
            f"{self.names[k]} = {values[row, k]:.6g} is outside limits.state_bounds "
            f"[{self.low[k]:g}, {self.high[k]:g}]"
        )
