"""A Khepera-like mobile robot with eight infrared sensors in a walled arena, book §3.3.2.

:class:`KheperaNavigation` builds the robot and its arena from a scenario
(``systems/khepera_train.yaml``, ``systems/khepera_test.yaml``) as a Drake diagram
(MultibodyPlant + SceneGraph): ``models/urdf/khepera.urdf`` on a PlanarJoint ``(x, y, yaw)``
and the arena's walls and obstacles registered as collision and visual geometry on the world
body. Every geometric question is answered by SceneGraph's ``QueryObject``:

- **Collision**: ``HasCollisions()`` with the robot's collision cylinder at the pose a move
  would reach (and half-way there).
- **Infrared distance**: the distance along each sensor's ray to the first obstacle, found by
  *sphere tracing* with ``ComputeSignedDistanceToPoint``: from the sensor's origin ``o`` on
  the rim, ``t <- t + phi(o + t u)`` with ``phi`` the signed distance to the nearest obstacle
  (the robot's own geometry left out), until ``phi < 0.1 mm`` (a hit at ``t``) or ``t`` passes
  the range (no hit). For a union of convex shapes this reaches the first hit along the ray
  from below without ever passing it. Drake 1.51's ``QueryObject`` has no ray cast; a thin
  box per ray with ``ComputePointPairPenetration`` would report *that* the ray is crossed,
  not *where* its first crossing is, so sphere tracing on the signed-distance query is the
  exact choice. One query from the robot's centre with threshold ``radius + range`` first
  tells whether any obstacle is near enough to be seen at all (in open space that single
  query settles all eight sensors).

**Observation.** The eight sensor values ``(s1..s8)`` in ``[0, 1023]`` (integers): s1 left
(+90 deg), s2 +45, s3 +10, s4 -10 (front), s5 -45, s6 right (-90), s7 -165, s8 +165 (back),
angles from the heading, the Khepera's layout. A reading is
``1023 (1 - d / range)^2`` for an obstacle at distance ``d`` along the ray (1023 touching,
0 at the 50 mm range and beyond), plus Gaussian noise (40 counts) when the ray hits,
rounded and clipped to ``[0, 1023]``. With nothing in range the sensor reads exactly 0, so
at least one sensor is 0 whenever the robot is not surrounded (the book's remark).

**Action.** ``0..3``: forward, backward, left rotation, right rotation, with fixed wheel
speeds ``[left, right]`` in encoder pulses per 10 ms (one pulse is 0.08 mm): (10, 10),
(-10, -10), (-5, 5), (5, -5). The book's speeds are in a missing figure; ours move
16 mm forward or turn 17 deg per 0.2 s control period.

**Dynamics.** Differential drive, integrated exactly along the arc for one control period.
Each wheel's speed is scaled by ``1 + 0.1 xi`` (slip) and the heading gets Gaussian noise of
0.03 rad per move, so transitions are strongly stochastic. A move whose end pose (or its
midpoint) collides with an obstacle is a collision: the robot stays where it was.

**Reward.** ``+1`` for a forward move without collision, ``-2`` for a collision, ``0``
otherwise; ``gamma = 0.9``.

**Start state.** Uniform over collision-free poses of the arena (the random walks), or the
scenario's fixed ``start`` (the tests).

**Episode end.** After ``horizon`` moves (100 in the training arena, 150 in the test), or at
the first collision when asked (``stop_on_collision``, the book's test protocol).

**Source.** Sugiyama (2015), *Statistical Reinforcement Learning*, §3.3.2; the arenas of
fig. 3.11 are missing and are our designs (documented in their YAML files). Not modelled:
the sensors' cross talk and their dependence on the obstacle's colour and angle.

The dynamics are kinematic (the Khepera's wheels are velocity controlled), so an episode sets
the plant's positions move by move instead of running a physics simulator; the diagram is
built once and its context reused. :func:`make_khepera_gym_env` exposes the task to
Gymnasium.
"""

# No "from __future__ import annotations": pydrake's yaml_load_typed reads the dataclass
# field types at run time.
import gc
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import Box, Cylinder, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import PlanarJoint
from pydrake.systems.framework import DiagramBuilder

from statrl_drake.data import Episodes, as_action_indices
from statrl_drake.drake.scenario import (
    ScenarioError,
    _check_keys,
    models_package_xml,
    systems_dir,
)

__all__ = [
    "ACTION_NAMES",
    "KheperaNavigation",
    "KheperaScenario",
    "KheperaStep",
    "load_khepera_scenario",
    "make_khepera_gym_env",
    "sensor_reading",
]

ACTION_NAMES = ("forward", "backward", "left", "right")
FORWARD = 0
_HIT_TOL = 1e-4
"""Sphere tracing stops this close to a surface (m)."""
_MAX_MARCH = 64
"""Iteration cap of one ray's sphere tracing."""


# ------------------------------------------------------------------ scenario
@dataclass
class Obstacle:
    """A vertical prism standing on the floor: ``box`` (``size = [lx, ly]``, rotated by
    ``yaw_deg`` about its centre) or ``cylinder`` (``size = [radius]``)."""

    shape: str = "box"
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    size: list[float] = field(default_factory=lambda: [0.1, 0.1])
    yaw_deg: float = 0.0


@dataclass
class ArenaSpec:
    """A rectangular room ``size = [x, y]`` (interior, centred at the origin), walled."""

    size: list[float] = field(default_factory=lambda: [0.8, 0.8])
    wall_thickness: float = 0.02
    wall_height: float = 0.05
    obstacles: list[Obstacle] = field(default_factory=list)


@dataclass
class RobotSpec:
    body_radius: float = 0.0275
    wheel_base: float = 0.053
    pulse_length: float = 8.0e-5
    """Distance one wheel-encoder pulse moves the wheel (m)."""
    control_period: float = 0.2


@dataclass
class SensorSpec:
    angles_deg: list[float] = field(default_factory=list)
    height: float = 0.018
    range: float = 0.05
    exponent: float = 2.0
    max_value: float = 1023.0
    noise: float = 40.0


@dataclass
class KheperaActionSpec:
    names: list[str] = field(default_factory=list)
    wheel_speeds: list[list[float]] = field(default_factory=list)
    """``[left, right]`` wheel speeds per action, pulses per 10 ms."""
    wheel_noise: float = 0.1
    heading_noise: float = 0.03


@dataclass
class KheperaRewardSpec:
    forward: float = 1.0
    collision: float = -2.0


@dataclass
class KheperaScenario:
    """``systems/khepera_*.yaml``: the arena, the robot, its sensors, actions and reward."""

    name: str = "khepera"
    description: str = ""
    source: str = ""
    robot_model: str = "package://statrl_drake_models/khepera.urdf"
    arena: ArenaSpec = field(default_factory=ArenaSpec)
    start: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Fixed start pose ``[x, y, yaw_deg]``."""
    robot: RobotSpec = field(default_factory=RobotSpec)
    sensors: SensorSpec = field(default_factory=SensorSpec)
    actions: KheperaActionSpec = field(default_factory=KheperaActionSpec)
    reward: KheperaRewardSpec = field(default_factory=KheperaRewardSpec)
    gamma: float = 0.9
    horizon: int = 100


def load_khepera_scenario(
    scenario: "str | os.PathLike | KheperaScenario" = "khepera_train",
) -> KheperaScenario:
    """A scenario by name in ``systems/`` (``"khepera_train"``, ``"khepera_test"``), by path,
    or as given; :class:`ScenarioError` names the field of a bad value."""
    if isinstance(scenario, KheperaScenario):
        s, origin = scenario, scenario.name
    else:
        p = Path(scenario)
        if not p.suffix:
            p = systems_dir() / f"{scenario}.yaml"
        if not p.is_file():
            raise ScenarioError(f"scenario file {str(p)!r} does not exist")
        text = p.read_text()
        _check_keys(yaml.safe_load(text), KheperaScenario, "", str(p))
        s, origin = yaml_load_typed(schema=KheperaScenario, data=text), str(p)
    _validate(s, origin)
    return s


def _validate(s: KheperaScenario, origin: str) -> None:
    def fail(where: str, message: str):
        raise ScenarioError(f"{origin}: {where}: {message}")

    if len(s.arena.size) != 2 or min(s.arena.size) <= 0:
        fail("arena.size", f"need [x, y] > 0, got {s.arena.size}")
    if not (s.arena.wall_thickness > 0 and s.arena.wall_height > 0):
        fail("arena", "wall_thickness and wall_height must be positive")
    for k, ob in enumerate(s.arena.obstacles):
        if ob.shape not in ("box", "cylinder"):
            fail(f"arena.obstacles[{k}].shape", f"must be 'box' or 'cylinder', got {ob.shape!r}")
        want = 2 if ob.shape == "box" else 1
        if len(ob.size) != want or min(ob.size) <= 0:
            fail(f"arena.obstacles[{k}].size", f"need {want} positive values, got {ob.size}")
        if len(ob.center) != 2:
            fail(f"arena.obstacles[{k}].center", f"need [x, y], got {ob.center}")
    if len(s.start) != 3:
        fail("start", f"need [x, y, yaw_deg], got {s.start}")
    r = s.robot
    if not (r.body_radius > 0 and r.wheel_base > 0 and r.pulse_length > 0):
        fail("robot", "body_radius, wheel_base and pulse_length must be positive")
    if not r.control_period > 0:
        fail("robot.control_period", f"must be positive, got {r.control_period}")
    se = s.sensors
    if len(se.angles_deg) < 1:
        fail("sensors.angles_deg", "need at least one sensor")
    if not (se.range > 0 and se.exponent > 0 and se.max_value > 0 and se.noise >= 0):
        fail("sensors", "range, exponent, max_value must be positive and noise >= 0")
    a = s.actions
    if len(a.wheel_speeds) < 1 or any(len(w) != 2 for w in a.wheel_speeds):
        fail("actions.wheel_speeds", "need a [left, right] pair per action")
    if a.names and len(a.names) != len(a.wheel_speeds):
        fail("actions.names", f"{len(a.names)} names for {len(a.wheel_speeds)} actions")
    if a.wheel_noise < 0 or a.heading_noise < 0:
        fail("actions", "wheel_noise and heading_noise must be >= 0")
    if not 0 <= s.gamma < 1:
        fail("gamma", f"must be in [0, 1), got {s.gamma}")
    if s.horizon < 1:
        fail("horizon", f"must be >= 1, got {s.horizon}")


def sensor_reading(distance: np.ndarray, spec: SensorSpec) -> np.ndarray:
    """Noise-free reading of obstacles at ``distance`` along the rays (``inf``: none):
    ``max_value (1 - d / range)^exponent`` inside the range, 0 beyond."""
    d = np.asarray(distance, dtype=float)
    frac = np.clip(1.0 - d / spec.range, 0.0, 1.0)
    return spec.max_value * frac**spec.exponent


@dataclass
class KheperaStep:
    """One move: the new pose, whether it collided, its reward."""

    pose: np.ndarray
    collided: bool
    reward: float


# ------------------------------------------------------------------ the task
class KheperaNavigation:
    """The navigation task of §3.3.2 in one arena (see the module docstring).

    Parameters
    ----------
    scenario:
        ``"khepera_train"`` (default), ``"khepera_test"``, a YAML path or a
        :class:`KheperaScenario`.
    sensor_noise, wheel_noise:
        ``False`` switches that noise off (for tests).

    Attributes
    ----------
    n_actions, state_dim, gamma, horizon, control_period, start_pose.
    """

    def __init__(
        self,
        scenario: "str | os.PathLike | KheperaScenario" = "khepera_train",
        sensor_noise: bool = True,
        wheel_noise: bool = True,
    ) -> None:
        self.scenario = load_khepera_scenario(scenario)
        s = self.scenario
        self.sensor_noise = bool(sensor_noise)
        self.wheel_noise = bool(wheel_noise)
        self.n_actions = len(s.actions.wheel_speeds)
        self.state_dim = len(s.sensors.angles_deg)
        self.gamma = float(s.gamma)
        self.horizon = int(s.horizon)
        self.control_period = float(s.robot.control_period)
        self.start_pose = np.array([s.start[0], s.start[1], math.radians(s.start[2])])
        speeds = np.asarray(s.actions.wheel_speeds, dtype=float)
        self.wheel_velocities = speeds * s.robot.pulse_length / 0.01  # (n_actions, 2) m/s
        angles = np.radians(np.asarray(s.sensors.angles_deg, dtype=float))
        self.sensor_angles = angles
        self._built = self._build(None)
        if self.collides(self.start_pose):
            raise ScenarioError(f"{s.name}: start: the pose {s.start} collides with the arena")

    # ------------------------------------------------------------ diagram
    def _build(self, meshcat):
        """Plant + SceneGraph (+ a MeshcatVisualizer), finalised and built; one context."""
        s = self.scenario
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        parser = Parser(plant)
        parser.package_map().AddPackageXml(str(models_package_xml()))
        (robot,) = parser.AddModels(url=s.robot_model)
        body = plant.GetBodyByName("base_link", robot)
        plant.AddJoint(
            PlanarJoint("khepera_planar", plant.world_frame(), body.body_frame(), np.zeros(3))
        )
        self._add_arena(plant)
        plant.Finalize()
        vis = None
        if meshcat is not None:
            from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

            vis = MeshcatVisualizer.AddToBuilder(
                builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1e9)
            )
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        plant_context = plant.GetMyMutableContextFromRoot(context)
        sg_context = scene_graph.GetMyContextFromRoot(context)
        inspector = scene_graph.model_inspector()
        own = set(
            inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(body.index()), Role.kProximity)
        )
        return {
            "diagram": diagram,
            "plant": plant,
            "scene_graph": scene_graph,
            "context": context,
            "plant_context": plant_context,
            "sg_context": sg_context,
            "query_port": scene_graph.get_query_output_port(),
            "own": own,
            "visualizer": vis,
        }

    def _add_arena(self, plant) -> None:
        a = self.scenario.arena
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
            world,
            floor,
            Box(lx + 2 * t, ly + 2 * t, 0.005),
            "floor",
            np.array([0.93, 0.92, 0.88, 1.0]),
        )

    def _query(self, pose: np.ndarray):
        b = self._built
        b["plant"].SetPositions(b["plant_context"], np.asarray(pose, dtype=float))
        return b["query_port"].Eval(b["sg_context"])

    # ------------------------------------------------------------ geometry
    def collides(self, pose: np.ndarray) -> bool:
        """Whether the robot at ``pose = (x, y, yaw)`` overlaps an obstacle or a wall."""
        return bool(self._query(pose).HasCollisions())

    def _nearest(self, query, point: np.ndarray, threshold: float) -> float:
        own = self._built["own"]
        best = math.inf
        for r in query.ComputeSignedDistanceToPoint(point, threshold):
            if r.id_G not in own and r.distance < best:
                best = r.distance
        return best

    def ray_distances(self, pose: np.ndarray) -> np.ndarray:
        """Distance along each sensor's ray to the first obstacle (``inf`` beyond range)."""
        se = self.scenario.sensors
        x, y, yaw = (float(v) for v in pose)
        query = self._query(pose)
        radius = self.scenario.robot.body_radius
        out = np.full(self.state_dim, math.inf)
        centre = np.array([x, y, se.height])
        if self._nearest(query, centre, radius + se.range) == math.inf:
            return out
        for k, angle in enumerate(self.sensor_angles):
            u = np.array([math.cos(yaw + angle), math.sin(yaw + angle), 0.0])
            origin = centre + radius * u
            t = 0.0
            for _ in range(_MAX_MARCH):
                d = self._nearest(query, origin + t * u, se.range - t + _HIT_TOL)
                if d == math.inf:
                    break
                if d < _HIT_TOL:
                    out[k] = t
                    break
                t += d
                if t >= se.range:
                    break
        return out

    def sense(self, pose: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """The eight sensor values at ``pose`` (noise from ``rng`` if sensor noise is on)."""
        d = self.ray_distances(pose)
        v = sensor_reading(d, self.scenario.sensors)
        hit = np.isfinite(d)
        if self.sensor_noise and rng is not None and hit.any():
            v[hit] = v[hit] + self.scenario.sensors.noise * rng.standard_normal(int(hit.sum()))
        return np.clip(np.rint(v), 0.0, self.scenario.sensors.max_value)

    # ------------------------------------------------------------ dynamics
    def drive(self, pose: np.ndarray, action: int, rng: np.random.Generator | None) -> np.ndarray:
        """The pose after one control period of ``action``, ignoring obstacles."""
        vl, vr = self.wheel_velocities[int(action)]
        ac = self.scenario.actions
        heading_noise = 0.0
        if self.wheel_noise and rng is not None:
            slip = 1.0 + ac.wheel_noise * rng.standard_normal(2)
            vl, vr = vl * slip[0], vr * slip[1]
            heading_noise = ac.heading_noise * rng.standard_normal()
        return self._arc(pose, vl, vr, heading_noise)

    def _arc(self, pose, vl: float, vr: float, heading_noise: float = 0.0, frac: float = 1.0):
        x, y, yaw = (float(v) for v in pose)
        dt = self.control_period * frac
        v, w = 0.5 * (vl + vr), (vr - vl) / self.scenario.robot.wheel_base
        if abs(w * dt) < 1e-9:
            x, y = x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw)
        else:
            x += v / w * (math.sin(yaw + w * dt) - math.sin(yaw))
            y -= v / w * (math.cos(yaw + w * dt) - math.cos(yaw))
        yaw = yaw + w * dt + heading_noise * frac
        return np.array([x, y, math.atan2(math.sin(yaw), math.cos(yaw))])

    def step(self, pose: np.ndarray, action: int, rng: np.random.Generator | None) -> KheperaStep:
        """One move from ``pose``: drive, check the end pose and the midpoint for a collision
        (the robot then stays), reward ``+1`` forward, ``-2`` collision, else ``0``."""
        a = int(action)
        if not 0 <= a < self.n_actions:
            raise ValueError(f"action must be in [0, {self.n_actions}), got {action!r}")
        pose = np.asarray(pose, dtype=float)
        end = self.drive(pose, a, rng)
        mid = 0.5 * (pose + end)
        mid[2] = pose[2] + 0.5 * math.remainder(end[2] - pose[2], 2 * math.pi)
        collided = self.collides(end) or self.collides(mid)
        rw = self.scenario.reward
        if collided:
            return KheperaStep(pose.copy(), True, float(rw.collision))
        return KheperaStep(end, False, float(rw.forward) if a == FORWARD else 0.0)

    # ------------------------------------------------------------ episodes
    def sample_start(self, rng: np.random.Generator, max_tries: int = 10_000) -> np.ndarray:
        """A uniformly random collision-free pose in the arena (rejection sampling)."""
        lx, ly = self.scenario.arena.size
        r = self.scenario.robot.body_radius
        for _ in range(int(max_tries)):
            pose = np.array(
                [
                    rng.uniform(-lx / 2 + r, lx / 2 - r),
                    rng.uniform(-ly / 2 + r, ly / 2 - r),
                    rng.uniform(-math.pi, math.pi),
                ]
            )
            if not self.collides(pose):
                return pose
        raise RuntimeError(f"no collision-free pose found in {max_tries} tries")

    def run(
        self,
        policy,
        horizon: int,
        rng: np.random.Generator,
        start: np.ndarray | None = None,
        stop_on_collision: bool = False,
    ) -> dict:
        """One episode: ``states (T'+1, 8)``, ``actions (T',)``, ``rewards (T',)``, ``poses
        (T'+1, 3)``, ``collided (T',)``; ``T' < horizon`` only if it stopped at a collision.

        ``policy.sample(states (1, 8), rng)`` chooses the actions; ``start=None`` draws a
        random free pose.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy Generator, got {type(rng).__name__}")
        pose = self.sample_start(rng) if start is None else np.asarray(start, dtype=float)
        states, poses, actions, rewards, hits = [self.sense(pose, rng)], [pose], [], [], []
        for _ in range(int(horizon)):
            a = as_action_indices(policy.sample(states[-1][None, :], rng), 1, self.n_actions)
            step = self.step(pose, int(a[0]), rng)
            pose = step.pose
            actions.append(int(a[0]))
            rewards.append(step.reward)
            hits.append(step.collided)
            poses.append(pose)
            states.append(self.sense(pose, rng))
            if stop_on_collision and step.collided:
                break
        return {
            "states": np.array(states),
            "actions": np.array(actions, dtype=np.int64),
            "rewards": np.array(rewards),
            "poses": np.array(poses),
            "collided": np.array(hits, dtype=bool),
        }

    def rollout(self, policy, n_episodes: int, horizon: int | None, rng) -> Episodes:
        """``n_episodes`` episodes of ``horizon`` moves from random free poses -> Episodes.

        Episode ``k`` draws from its own child generator (``rng.spawn``), so its samples do
        not depend on how many episodes are collected. A policy with ``log_prob`` gets its
        log-probabilities recorded as ``logp_behavior``.
        """
        horizon = self.horizon if horizon is None else int(horizon)
        if int(n_episodes) < 1 or horizon < 1:
            raise ValueError(f"need n_episodes >= 1 and horizon >= 1, got {n_episodes}, {horizon}")
        runs = [self.run(policy, horizon, child) for child in rng.spawn(int(n_episodes))]
        states = np.stack([r["states"] for r in runs])
        actions = np.stack([r["actions"] for r in runs])
        rewards = np.stack([r["rewards"] for r in runs])
        logp = None
        if hasattr(policy, "log_prob"):
            flat = states[:, :-1].reshape(-1, self.state_dim)
            logp = np.asarray(policy.log_prob(flat, actions.reshape(-1))).reshape(actions.shape)
        return Episodes(states, actions, rewards, logp_behavior=logp, n_actions=self.n_actions)

    # ------------------------------------------------------------ Meshcat
    def record(self, poses: np.ndarray, path, period: float | None = None) -> Path:
        """Meshcat HTML (``Meshcat.StaticHtml()``) replaying the poses ``(T, 3)``."""
        from pydrake.geometry import Meshcat, MeshcatParams

        poses = np.asarray(poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
            raise ValueError(f"poses has shape {poses.shape}, expected finite (T, 3)")
        period = self.control_period if period is None else float(period)
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        meshcat = Meshcat(MeshcatParams(host="localhost"))
        try:
            b = self._build(meshcat)
            vis = b["visualizer"]
            vis.StartRecording(set_transforms_while_recording=False)
            for k, pose in enumerate(poses):
                b["context"].SetTime(k * period)
                b["plant"].SetPositions(b["plant_context"], pose)
                b["diagram"].ForcedPublish(b["context"])
            vis.StopRecording()
            vis.PublishRecording()
            lx, ly = self.scenario.arena.size
            meshcat.SetProperty("/Grid", "visible", False)
            meshcat.SetProperty("/Axes", "visible", False)
            meshcat.SetCameraPose([0.0, -0.35 * ly, 1.1 * max(lx, ly)], [0.0, 0.0, 0.0])
            out.write_text(meshcat.StaticHtml())
        finally:
            del meshcat
            gc.collect()
        return out

    def __repr__(self) -> str:
        return f"KheperaNavigation({self.scenario.name!r})"


# ------------------------------------------------------------------ Gymnasium
def make_khepera_gym_env(
    scenario: "str | os.PathLike | KheperaScenario" = "khepera_train",
    max_episode_steps: int | None = -1,
    fixed_start: bool = False,
    terminate_on_collision: bool = False,
):
    """The navigation task as a ``gymnasium.Env`` (needs the optional ``gymnasium``).

    Observation: ``Box(0, 1023, (8,), float64)``, the sensor values; action: ``Discrete(4)``
    (forward, backward, left, right); reward as in the task. ``reset(seed=...)`` starts at a
    random free pose (``fixed_start``: the scenario's start); ``terminated`` at a collision
    when ``terminate_on_collision``. ``max_episode_steps=-1`` truncates at the scenario's
    horizon, ``None`` returns the env without a time limit. ``info`` holds the pose and
    whether the move collided.
    """
    try:
        import gymnasium as gym
    except ImportError as error:  # pragma: no cover - gymnasium is a test dependency
        raise ImportError(
            "make_khepera_gym_env needs gymnasium: pip install 'statrl_drake[gym]'"
        ) from error

    task = KheperaNavigation(scenario)
    high = task.scenario.sensors.max_value

    class KheperaGymEnv(gym.Env):
        """The Khepera task of §3.3.2 for Gymnasium (see :func:`make_khepera_gym_env`)."""

        metadata = {"render_modes": []}

        def __init__(self) -> None:
            self.task = task
            self.observation_space = gym.spaces.Box(0.0, high, (task.state_dim,), dtype=np.float64)
            self.action_space = gym.spaces.Discrete(task.n_actions)
            self._pose = task.start_pose.copy()

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            rng = self.np_random
            self._pose = task.start_pose.copy() if fixed_start else task.sample_start(rng)
            return task.sense(self._pose, rng), {"pose": self._pose.copy()}

        def step(self, action):
            if not self.action_space.contains(action):
                raise ValueError(f"action must be in Discrete({task.n_actions}), got {action!r}")
            step = task.step(self._pose, int(action), self.np_random)
            self._pose = step.pose
            obs = task.sense(self._pose, self.np_random)
            info = {"pose": self._pose.copy(), "collided": step.collided}
            return obs, step.reward, bool(terminate_on_collision and step.collided), False, info

    env = KheperaGymEnv()
    if max_episode_steps is None:
        return env
    steps = task.horizon if max_episode_steps == -1 else int(max_episode_steps)
    return gym.wrappers.TimeLimit(env, max_episode_steps=steps)
