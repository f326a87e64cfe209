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
built once and its context reused. ``make_gym_env("khepera")``
(:func:`statrl_drake.drake.gym.make_gym_env`) exposes the task to Gymnasium, and
``record(task, policy, path)`` (:func:`statrl_drake.drake.meshcat.record`) records an
episode.
"""

import copy
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Role
from pydrake.systems.framework import DiagramBuilder

from statrl_drake.data import Episodes, as_action_indices
from statrl_drake.drake.diagram import add_task
from statrl_drake.drake.errors import InvalidSampleError
from statrl_drake.drake.registry import RobotTask, register_task
from statrl_drake.drake.scenario import InfraredSpec, Scenario, ScenarioError, load_scenario
from statrl_drake.rollout import draw_one

__all__ = ["ACTION_NAMES", "KheperaNavigation", "KheperaStep", "sensor_reading"]

ACTION_NAMES = ("forward", "backward", "left", "right")
FORWARD = 0
REWARD_NAME = "forward_without_collision"
"""The reward this task computes (``reward.name`` of its scenarios)."""
_HIT_TOL = 1e-4
"""Sphere tracing stops this close to a surface (m)."""
_MAX_MARCH = 64
"""Iteration cap of one ray's sphere tracing."""


def _scenario_of(scenario) -> Scenario:
    """The task's scenario: a :class:`Scenario`, a name in ``systems/`` or a path; it must
    have the sections of a differential-drive robot in an arena and this task's reward."""
    s = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if isinstance(scenario, Scenario):
        s.validate(s.origin)
    if s.differential_drive is None:
        raise ScenarioError(f"{s.origin}: differential_drive: the Khepera task needs one")
    if s.reward.name != REWARD_NAME:
        raise ScenarioError(f"{s.origin}: reward.name: this task computes {REWARD_NAME!r}, "
                            f"got {s.reward.name!r}")  # fmt: skip
    if set(s.reward.params) != {"forward", "collision"}:
        raise ScenarioError(f"{s.origin}: reward.params: {REWARD_NAME} takes forward and "
                            f"collision, got {sorted(s.reward.params)}")  # fmt: skip
    return s


def sensor_reading(distance: np.ndarray, spec: InfraredSpec) -> np.ndarray:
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
@register_task("khepera")
class KheperaNavigation(RobotTask):
    """The navigation task of §3.3.2 in one arena (see the module docstring).

    Parameters
    ----------
    scenario:
        ``"khepera_train"`` (default), ``"khepera_test"``, a YAML path or a
        :class:`~statrl_drake.drake.scenario.Scenario` with the sections
        ``differential_drive``, ``infrared`` and ``plant.arena``.
    sensor_noise, wheel_noise:
        ``False`` switches that noise off (for tests).

    Attributes
    ----------
    n_actions, state_dim, gamma, horizon, control_period, start_pose; ``arena``,
    ``robot`` and ``sensors``: the scenario's ``plant.arena``, ``differential_drive`` and
    ``infrared`` sections.
    """

    scenario_name = "khepera_train"
    discrete = True
    initial_states_unavailable_reason = (
        "an observation is a noisy sensor reading, which does not determine a pose; "
        "run(policy, horizon, rng, start=pose) starts from a pose"
    )
    reward_unavailable_reason = (
        "its reward is -2 for a move that collided (the robot stays where it was), which the "
        "infrared readings before and after the move do not determine"
    )

    def __init__(
        self,
        scenario: "str | os.PathLike | Scenario | None" = None,
        sensor_noise: bool = True,
        wheel_noise: bool = True,
    ) -> None:
        self.scenario = _scenario_of(self.scenario_name if scenario is None else scenario)
        s = self.scenario
        self.arena, self.robot, self.sensors = s.plant.arena, s.differential_drive, s.infrared
        self.sensor_noise = bool(sensor_noise)
        self.wheel_noise = bool(wheel_noise)
        self.n_actions = len(s.actions.values)
        self.state_dim = len(self.sensors.angles_deg)
        self.gamma = 0.9 if s.gamma is None else float(s.gamma)
        self.horizon = int(s.horizon)
        self.control_period = float(s.control_period)
        start = self.robot.start
        self.start_pose = np.array([start[0], start[1], math.radians(start[2])])
        speeds = np.asarray(s.actions.values, dtype=float)
        self.wheel_velocities = speeds * self.robot.pulse_length / 0.01  # (n_actions, 2) m/s
        angles = np.radians(np.asarray(self.sensors.angles_deg, dtype=float))
        self.sensor_angles = angles
        self._built = self._build()
        if self.collides(self.start_pose):
            raise ScenarioError(
                f"{s.origin}: differential_drive.start: the pose {start} collides with the arena"
            )

    # ------------------------------------------------------------ diagram
    def _build(self):
        """The scenario's plant alone (:func:`~statrl_drake.drake.diagram.add_task` without a
        driver: the robot on its planar joint, the arena's walls and obstacles) + SceneGraph,
        built; one context. The moves are kinematic (:meth:`step`): the plant answers the
        geometry queries of the infrared sensors and the collision check."""
        builder = DiagramBuilder()
        handle = add_task(builder, self).handle
        plant, scene_graph = handle.plant, handle.scene_graph
        body = plant.GetJointByName(self.robot.joint).child_body()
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
        }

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
        se = self.sensors
        x, y, yaw = (float(v) for v in pose)
        query = self._query(pose)
        radius = self.robot.body_radius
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
        v = sensor_reading(d, self.sensors)
        hit = np.isfinite(d)
        if self.sensor_noise and rng is not None and hit.any():
            v[hit] = v[hit] + self.sensors.noise * rng.standard_normal(int(hit.sum()))
        return np.clip(np.rint(v), 0.0, self.sensors.max_value)

    # ------------------------------------------------------------ dynamics
    def drive(self, pose: np.ndarray, action: int, rng: np.random.Generator | None) -> np.ndarray:
        """The pose after one control period of ``action``, ignoring obstacles."""
        vl, vr = self.wheel_velocities[int(action)]
        drive = self.robot
        heading_noise = 0.0
        if self.wheel_noise and rng is not None:
            slip = 1.0 + drive.wheel_noise * rng.standard_normal(2)
            vl, vr = vl * slip[0], vr * slip[1]
            heading_noise = drive.heading_noise * rng.standard_normal()
        return self._arc(pose, vl, vr, heading_noise)

    def _arc(self, pose, vl: float, vr: float, heading_noise: float = 0.0, frac: float = 1.0):
        x, y, yaw = (float(v) for v in pose)
        dt = self.control_period * frac
        v, w = 0.5 * (vl + vr), (vr - vl) / self.robot.wheel_base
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
        rw = self.scenario.reward.params
        if collided:
            return KheperaStep(pose.copy(), True, float(rw["collision"]))
        return KheperaStep(end, False, float(rw["forward"]) if a == FORWARD else 0.0)

    # ------------------------------------------------------------ episodes
    def sample_start(self, rng: np.random.Generator, max_tries: int = 10_000) -> np.ndarray:
        """A uniformly random collision-free pose in the arena (rejection sampling)."""
        lx, ly = self.arena.size
        r = self.robot.body_radius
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

    def run_episodes(
        self, policy, n_episodes, horizon, rng, *, initial_states, param_sampler
    ) -> Episodes:
        """``n_episodes`` episodes of ``horizon`` moves from random free poses -> Episodes.

        Episode ``k`` draws from its own child generator (``rng.spawn``), so its samples do
        not depend on how many episodes are collected: its start pose, then (with
        ``param_sampler``) the policy's parameter vector for the episode, recorded as
        ``policy_params``, then its moves. A policy with ``log_prob`` gets its
        log-probabilities recorded as ``logp_behavior`` (not with ``param_sampler``).

        ``initial_states`` is refused (see :attr:`initial_states_unavailable_reason`).
        """
        self.check_initial_states(initial_states)
        runs, thetas = [], []
        for k, child in enumerate(rng.spawn(n_episodes)):
            acting = policy
            if param_sampler is not None:
                try:  # a failed draw keeps the episodes finished before it
                    theta = draw_one(param_sampler, child)
                except Exception as err:
                    finished = self._episodes(policy, runs, thetas) if runs else None
                    raise InvalidSampleError.of(self.name, k, err, finished) from err
                acting = copy.deepcopy(policy)
                acting.params = theta
                thetas.append(theta)
            runs.append(self.run(acting, horizon, child))
        return self._episodes(policy, runs, thetas)

    def _episodes(self, policy, runs: list[dict], thetas: list) -> Episodes:
        """The episodes of :meth:`run`'s results (and their parameter rows, if drawn)."""
        states = np.stack([r["states"] for r in runs])
        actions = np.stack([r["actions"] for r in runs])
        rewards = np.stack([r["rewards"] for r in runs])
        logp = None
        if hasattr(policy, "log_prob") and not thetas:
            flat = states[:, :-1].reshape(-1, self.state_dim)
            logp = np.asarray(policy.log_prob(flat, actions.reshape(-1))).reshape(actions.shape)
        return Episodes(
            states,
            actions,
            rewards,
            logp_behavior=logp,
            n_actions=self.n_actions,
            policy_params=np.array(thetas) if thetas else None,
        )

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 8)`` sensor readings at ``n`` random free poses (each pose, then its
        reading's noise, drawn with ``rng``)."""
        return np.array([self.sense(self.sample_start(rng), rng) for _ in range(int(n))])

    @property
    def observation_dim(self) -> int:
        return self.state_dim

    @property
    def state_low(self) -> np.ndarray:
        return np.zeros(self.state_dim)

    @property
    def state_high(self) -> np.ndarray:
        return np.full(self.state_dim, float(self.sensors.max_value))

    # ------------------------------------------------------------ Meshcat
    def replay(self, policy, seed: int = 0, horizon=None, params=None, frame_period=None):
        """One episode of ``policy`` from a random free pose (``np.random.default_rng(seed)``),
        as a :class:`~statrl_drake.drake.registry.Replay` of its poses."""
        if params is not None:
            policy = _with_params(policy, params)
        horizon = self.horizon if horizon is None else int(horizon)
        poses = self.run(policy, horizon, np.random.default_rng(seed))["poses"]
        return self.replay_of(poses)

    def replay_of(self, poses: np.ndarray, period: float | None = None):
        """The :class:`~statrl_drake.drake.registry.Replay` of poses ``(T, 3)``, one per
        ``period`` (default: the control period), seen from above the arena."""
        from statrl_drake.drake.registry import Replay

        poses = np.asarray(poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
            raise ValueError(f"poses has shape {poses.shape}, expected finite (T, 3)")
        period = self.control_period if period is None else float(period)
        lx, ly = self.arena.size

        def view(meshcat) -> None:
            meshcat.SetProperty("/Grid", "visible", False)
            meshcat.SetProperty("/Axes", "visible", False)
            meshcat.SetCameraPose([0.0, -0.35 * ly, 1.1 * max(lx, ly)], [0.0, 0.0, 0.0])

        times = period * np.arange(poses.shape[0])
        return Replay(times, poses, self.scenario, publish_period=period, view=view)

    def record(self, poses: np.ndarray, path, period: float | None = None) -> Path:
        """Meshcat HTML (``Meshcat.StaticHtml()``) replaying the poses ``(T, 3)``."""
        from statrl_drake.drake.meshcat import save_replay

        return save_replay(self.replay_of(poses, period), path)

    # ------------------------------------------------------------ Gymnasium
    def gym_env(self, gym, fixed_start: bool = False, terminate_on_collision: bool = False):
        """The navigation task as a ``gymnasium.Env`` (``gym``: the gymnasium module);
        :func:`statrl_drake.drake.gym.make_gym_env` adds the time limit.

        Observation: ``Box(0, 1023, (8,), float64)``, the sensor values; action:
        ``Discrete(4)`` (forward, backward, left, right); reward as in the task.
        ``reset(seed=...)`` starts at a random free pose (``fixed_start``: the scenario's
        start); ``terminated`` at a collision when ``terminate_on_collision``. ``info`` holds
        the pose and whether the move collided.
        """
        task = self
        high = task.sensors.max_value

        class KheperaGymEnv(gym.Env):
            """The Khepera task of §3.3.2 for Gymnasium (see :meth:`KheperaNavigation.gym_env`)."""

            metadata = {"render_modes": []}

            def __init__(self) -> None:
                self.task = task
                self.observation_space = gym.spaces.Box(
                    0.0, high, (task.state_dim,), dtype=np.float64
                )
                self.action_space = gym.spaces.Discrete(task.n_actions)
                self._pose = task.start_pose.copy()

            def reset(self, *, seed=None, options=None):
                super().reset(seed=seed)
                rng = self.np_random
                self._pose = task.start_pose.copy() if fixed_start else task.sample_start(rng)
                return task.sense(self._pose, rng), {"pose": self._pose.copy()}

            def step(self, action):
                if not self.action_space.contains(action):
                    raise ValueError(
                        f"action must be in Discrete({task.n_actions}), got {action!r}"
                    )
                step = task.step(self._pose, int(action), self.np_random)
                self._pose = step.pose
                obs = task.sense(self._pose, self.np_random)
                info = {"pose": self._pose.copy(), "collided": step.collided}
                done = bool(terminate_on_collision and step.collided)
                return obs, step.reward, done, False, info

        return KheperaGymEnv()

    def __repr__(self) -> str:
        return f"KheperaNavigation({self.scenario.name!r})"


def _with_params(policy, params):
    import copy

    policy = copy.deepcopy(policy)
    policy.params = np.asarray(params, dtype=float)
    return policy
