"""The CB-i humanoid reaching tasks of Sugiyama (2015) §9.3.3 (and §10.3.2) on Drake.

=======================  ===============================  ================================
name                     class                            book
=======================  ===============================  ================================
``humanoid_2dof``        :class:`HumanoidReach2Dof`       §9.3.3.2 (Figs. 9.6-9.8),
                                                          §10.3.2.2
``humanoid_9dof``        :class:`HumanoidReach9Dof`       §9.3.3.3 (Figs. 9.9-9.10),
                                                          §10.3.2.3
``humanoid_2dof_noisy``  :class:`HumanoidReach2DofNoisy`  §10.3.2.2 (Figs. 10.8-10.10):
                                                          bimodal actuator noise, ch. 10
                                                          reward constants
``humanoid_9dof_noisy``  :class:`HumanoidReach9DofNoisy`  §10.3.2.3 (Figs. 10.11-10.13)
=======================  ===============================  ================================

The robot is ``models/urdf/cbi_upper_body.urdf``: the upper body of a humanoid about the size
of CB-i, its pelvis welded to the world, 9 revolute joints driven by the book's PD law. The
reward is :func:`humanoid_reach` (``exp(-10 d) - 0.0005 min(c, 10000)``); its control cost
compares each target with the joint's angle at the decision instant
(:class:`~statrl_drake.drake.rewards.StepData` carries both states of a transition), so it is
a reward ``r(s, a, s')`` like any scenario's, on plant states and on observations alike. A
plain ``DrakeEnv`` of the scenario file computes the same rewards; the classes here add the
book's geometry, linear policy and the observation box of the joint stops.

The forward kinematics of the right hand are written out in numpy
(:func:`right_hand_position`, vectorised over any batch shape), so that rewards of whole
rollouts are one array expression; a test checks them against Drake's own kinematics of the
URDF.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from statrl_drake.drake.env import DrakeEnv
from statrl_drake.drake.registry import register_task
from statrl_drake.drake.rewards import StepData, register_reward
from statrl_drake.drake.scenario import Scenario, ScenarioError, load_scenario
from statrl_drake.features import ConstantFeature, FeatureConcat, LinearStateFeatures
from statrl_drake.policies import DeterministicLinearPolicy, ParameterFree

__all__ = [
    "JOINTS",
    "ELBOWS",
    "GEOMETRY",
    "UpperBodyGeometry",
    "right_hand_position",
    "angle_control_cost",
    "torque_control_cost",
    "reach_reward",
    "humanoid_reach",
    "humanoid_reach_torque",
    "HumanoidReach",
    "HumanoidReach2Dof",
    "HumanoidReach9Dof",
    "HumanoidReach4Dof",
    "HumanoidReach2DofNoisy",
    "HumanoidReach9DofNoisy",
    "RandomTargetPolicy",
]

JOINTS: tuple[str, ...] = (
    "right_shoulder_pitch",
    "right_shoulder_roll",
    "right_elbow_pitch",
    "left_shoulder_pitch",
    "left_shoulder_roll",
    "left_elbow_pitch",
    "waist_yaw",
    "torso_roll",
    "torso_pitch",
)
"""The 9 joints in the book's order (§9.3.3.1), the order of the 9-joint state and action."""

ELBOWS: tuple[str, ...] = ("right_elbow_pitch", "left_elbow_pitch")
"""The joints with the soft gains (Kp 200, Kd 10); all others have Kp 2000, Kd 100."""

RAD_TO_DEG = 180.0 / math.pi


# ------------------------------------------------------------------ kinematics
@dataclass(frozen=True)
class UpperBodyGeometry:
    """Joint positions of ``cbi_upper_body.urdf`` [m] (world: x forward, y left, z up).

    Attributes
    ----------
    waist:
        World position of the waist centre, where the three waist axes meet.
    right_shoulder, left_shoulder:
        Shoulder centres in the torso frame (origin at the waist centre).
    upper_arm:
        Shoulder centre to elbow axis.
    forearm:
        Elbow axis to the hand centre (the end effector).
    """

    waist: tuple[float, float, float] = (0.0, 0.0, 0.90)
    right_shoulder: tuple[float, float, float] = (0.0, -0.20, 0.36)
    left_shoulder: tuple[float, float, float] = (0.0, 0.20, 0.36)
    upper_arm: float = 0.28
    forearm: float = 0.30


GEOMETRY = UpperBodyGeometry()


def _rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` about a coordinate axis by ``angle`` (right-handed)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(c), np.zeros_like(c)
    if axis == "x":
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == "y":
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def right_hand_position(
    angles: Mapping[str, np.ndarray], geometry: UpperBodyGeometry = GEOMETRY
) -> np.ndarray:
    """World position ``(..., 3)`` of the right hand's centre.

    Parameters
    ----------
    angles:
        Joint angles [rad] by name, each of the same batch shape; ``waist_yaw``,
        ``torso_roll``, ``torso_pitch``, ``right_shoulder_pitch``, ``right_shoulder_roll``
        and ``right_elbow_pitch`` are used (the left arm does not move the right hand).
    geometry:
        The robot's dimensions (those of the URDF by default).

    Notes
    -----
    The chain of the URDF: torso ``R_T = Rz(yaw) Rx(-roll) Ry(pitch)`` about the waist; the
    upper arm ``R_U = R_T Ry(-shoulder_pitch) Rx(-shoulder_roll)`` about the shoulder; the
    forearm ``R_F = R_U Ry(-elbow)``; hand = shoulder + ``R_U (0, 0, -upper_arm)`` +
    ``R_F (0, 0, -forearm)``.
    """
    q = {name: np.asarray(angles[name], dtype=float) for name in JOINTS if "left" not in name}
    torso = (
        _rotation("z", q["waist_yaw"])
        @ _rotation("x", -q["torso_roll"])
        @ _rotation("y", q["torso_pitch"])
    )
    upper = (
        torso
        @ _rotation("y", -q["right_shoulder_pitch"])
        @ _rotation("x", -q["right_shoulder_roll"])
    )
    fore = upper @ _rotation("y", -q["right_elbow_pitch"])
    shoulder = np.asarray(geometry.waist) + torso @ np.asarray(geometry.right_shoulder)
    elbow = shoulder - geometry.upper_arm * upper[..., :, 2]
    return elbow - geometry.forearm * fore[..., :, 2]


# ---------------------------------------------------------------------- reward
def angle_control_cost(data: StepData) -> np.ndarray:
    """``c_t = sum_i (a_i - q_i(t))^2`` over the commanded joints, in degrees squared.

    ``a_i`` is the applied target angle, ``q_i(t)`` the joint angle when it was commanded.
    """
    q = np.stack([data.previous_positions[j] for j in data.command_joints], axis=-1)
    return np.sum(((data.commands - q) * RAD_TO_DEG) ** 2, axis=-1)


def torque_control_cost(data: StepData) -> np.ndarray:
    """``c_t = sum_i tau_i^2`` [N^2 m^2], the book's PD torque at the decision instant.

    ``tau_i = Kp_i (a_i - q_i(t)) - Kd_i qdot_i(t)``: the torque the controller applies
    the moment the new target arrives.
    """
    q = np.stack([data.previous_positions[j] for j in data.command_joints], axis=-1)
    v = np.stack([data.previous_velocities[j] for j in data.command_joints], axis=-1)
    tau = data.command_kp * (data.commands - q) - data.command_kd * v
    return np.sum(tau**2, axis=-1)


def reach_reward(
    distance: np.ndarray,
    cost: np.ndarray,
    distance_scale: float = 10.0,
    cost_weight: float = 0.0005,
    cost_cap: float = 10000.0,
) -> np.ndarray:
    """``r = exp(-distance_scale d) - cost_weight min(c, cost_cap)`` (§9.3.3.1).

    The book's constants are the defaults; §10.3.2.1 uses ``cost_weight = 5e-6`` and
    ``cost_cap = 1e6``.
    """
    d = np.asarray(distance, dtype=float)
    return np.exp(-distance_scale * d) - cost_weight * np.minimum(cost, cost_cap)


def _reach_reward_with(control_cost: Callable[[StepData], np.ndarray], name: str, doc: str):
    """The registered reaching reward ``name`` whose control cost ``c`` is ``control_cost``:
    :func:`reach_reward` of the right hand's distance to the target and that cost."""

    def reward(
        data: StepData,
        target_x: float = 0.0,
        target_y: float = 0.0,
        target_z: float = 0.0,
        distance_scale: float = 10.0,
        cost_weight: float = 0.0005,
        cost_cap: float = 10000.0,
    ) -> np.ndarray:
        target = np.array([target_x, target_y, target_z])
        distance = np.linalg.norm(right_hand_position(data.positions) - target, axis=-1)
        return reach_reward(distance, control_cost(data), distance_scale, cost_weight, cost_cap)

    reward.__name__ = reward.__qualname__ = name
    reward.__doc__ = doc
    return register_reward(name)(reward)


humanoid_reach = _reach_reward_with(
    angle_control_cost,
    "humanoid_reach",
    """The reaching reward with :func:`angle_control_cost` (the tasks' default).

    ``d`` is the distance [m] from the right hand (after the transition) to the target
    ``(target_x, target_y, target_z)``; ``c`` the squared target-angle errors in degrees^2
    when the targets were commanded.
    """,
)
humanoid_reach_torque = _reach_reward_with(
    torque_control_cost,
    "humanoid_reach_torque",
    """The reaching reward with :func:`torque_control_cost` (an alternative reading of c).""",
)

_REACH_REWARDS = ("humanoid_reach", "humanoid_reach_torque")


# -------------------------------------------------------------------- policy
# --------------------------------------------------------------------- tasks
def _weld_translation(scenario: Scenario, child: str) -> np.ndarray | None:
    for directive in scenario.plant.directives:
        weld = directive.add_weld
        if weld is not None and weld.child == child and weld.X_PC is not None:
            return np.asarray(weld.X_PC.translation, dtype=float)
    return None


class HumanoidReach(DrakeEnv):
    """Reaching with the right hand of the simulated CB-i upper body (book §9.3.3).

    The two tasks, :class:`HumanoidReach2Dof` and :class:`HumanoidReach9Dof`, share
    everything but which joints the policy commands and where the target is.

    **Observation.** The commanded joints' angles [rad], then their angular velocities
    [rad/s], in the book's joint order (:data:`JOINTS`): 4 entries for 2 joints, 18 for 9.
    Angles are measured from the zero pose of the URDF (upright, arms straight down).

    **Action.** The target angle [rad] of each commanded joint (a box; a command outside it
    is clipped to it). The box lies 0.1 rad inside the URDF's joint stops.

    **Dynamics.** ``models/urdf/cbi_upper_body.urdf`` with gravity 9.81 and the pelvis welded
    to the world. Each joint is driven by the book's PD law
    ``tau_i = Kp_i (a_i - q_i) - Kd_i qdot_i`` [N m], ``Kp = 200, Kd = 10`` on the elbows
    and ``2000, 100`` on the other joints (gains in N m/rad and N m s/rad: the only units in
    which they make sense for a human-sized robot; in degrees they would be 57 times
    stiffer). The policy acts every 0.05 s; its target is held until the next decision,
    while the plant and its PD controller run in Drake's C++ loop.

    *Integration.* A discrete MultibodyPlant with 10 ms steps, the PD law's ``-Kd qdot``
    term being the joints' viscous damping (``plant.pd_damping: joint``), which Drake's
    discrete solver treats implicitly, and ``Kp (a - q)`` the actuator torque, treated
    explicitly. Because ``Kd / Kp = 1/20`` on every joint this is stable for any step below
    0.1 s, whatever the inertia. The book's gains on a human-sized arm are stiff (closed-loop
    poles down to -2e3 1/s at the start pose, -2e4 near the shoulder's gimbal pose), which
    holds an error-controlled RK3 integration of the continuous plant to steps of ~2 ms or
    less, about 25 times slower.
    Like any first-order step it adds some numerical damping: over one control period the
    joint angles differ from the continuous plant's by about 0.02 rad (median of the worst
    joint; 0.03 at most), against a typical motion of 0.09 rad
    (``experiments/bench/bench_humanoid.py``). The joint limits are enforced by the
    discrete solver; violent policies (the book's initial PGPE prior) drive the elbows and
    the torso into them in about a tenth of the steps, which doubles an episode's cost.

    Chosen here, because the book does not give them:

    - *Size and mass.* About 1.55 m tall and 85 kg in total like CB-i, of which the
      moving upper body is 47 kg (torso with head 36, each arm 5, waist housings 1); the
      waist centre at 0.90 m, shoulders 0.36 m above it and 0.20 m to the side, upper arm
      0.28 m, elbow to hand centre 0.30 m. See the URDF's header for every number.
    - *Joint limits* [rad] (hardware stops, enforced by the plant; the action box is 0.1
      inside, so a commanded target never presses a joint into its stop): waist yaw
      ``+-1.1``, torso roll ``+-0.6``, torso pitch ``[-0.5, 1.1]``, shoulder pitch
      ``[-1.1, 3.1]``, shoulder roll ``[-0.6, 2.9]``, elbow ``[-0.1, 2.6]``.
    - *Units.* Radians throughout, as §11.3.2 states; §10.3.2 states degrees. A linear
      policy ``a = theta^T s`` without a constant does the same in either unit (both sides
      scale by 180/pi), so the choice matters only for action noise and the control cost.
    - *Control period* 0.05 s, the time constant ``Kd / Kp`` of the book's PD law: the
      book's learned policies reach the target "within 10 time steps", here a brisk 0.5 s
      reach; an episode of ``T = 100`` steps is 5 s.
    - *Control cost* ``c_t`` (the book: "the sum of control costs for each joint"): by
      default :func:`angle_control_cost`, ``sum_i (a_i - q_i(t))^2`` in degrees^2 over the
      commanded joints, the squared PD position error when the target is sent. In these
      units the book's constants weigh cost against distance sensibly (a 10 degree step
      costs 0.05, a 45 degree step 1.0, the cap 5 is a 100 degree step). The alternative
      reward ``humanoid_reach_torque`` uses the PD torque squared, which with ``Kp = 2000``
      reaches the cap 10000 at a 3 degree shoulder step; it fits §10.3.2's constants
      (``5e-6 min(c, 1e6)``) better.

    **Reward.** ``r_t = exp(-10 d_{t+1}) - 0.0005 min(c_t, 10000)`` with ``d_{t+1}`` the
    distance [m] between the right hand's centre and the target after the step.

    **Start state.** Fixed: standing straight, arms down, at rest; both shoulder rolls at
    0.1 rad (arms just clear of the body) and both elbows at 0.3 rad (relaxed), every other
    angle 0; the hand centre at ``(0.089, -0.257, 0.696)`` m. Not all zero on purpose: with
    ``phi(s) = s`` and ``s_0 = 0`` a linear policy would command ``a = 0`` for the whole
    episode, whatever its parameters.

    **Episode end.** After the horizon, ``T = 100`` steps (the book's ``gamma = 0.9``
    discounting is the learner's business).

    **Source.** Sugiyama (2015), *Statistical Reinforcement Learning*, §9.3.3 (also
    §10.3.2, §11.3.2); the robot: Cheng et al. (2007), CB-i.
    """

    scenario_name: str = ""

    def __init__(self, scenario: Scenario | str | os.PathLike | None = None, **kwargs) -> None:
        if scenario is None:
            scenario = load_scenario(self.scenario_name)
        super().__init__(scenario, **kwargs)
        s = self.scenario
        if s.reward.name not in _REACH_REWARDS:
            raise ScenarioError(
                f"{s.origin}: reward.name: a humanoid reaching task needs one of "
                f"{_REACH_REWARDS}, got {s.reward.name!r}"
            )
        known = self.plant_handle.position_index
        missing = [j for j in JOINTS if j not in known and j not in self.fixed_joints]
        if missing:
            raise ScenarioError(f"{s.origin}: the plant lacks the CB-i joints {missing}")
        self._command_joints = self.command_joints
        if any(a.pd is None for a in s.actuators):
            raise ScenarioError(f"{s.origin}: actuators: every humanoid joint needs PD gains")
        shown = _weld_translation(s, "target::target")
        if shown is not None and not np.allclose(shown, self.target, atol=1e-9):
            raise ScenarioError(
                f"{s.origin}: the target ball is welded at {shown.tolist()}, but the reward's "
                f"target is {self.target.tolist()}"
            )

    # ---------------------------------------------------------------- geometry
    @property
    def target(self) -> np.ndarray:
        """``(3,)`` world position of the target object [m]."""
        p = self.scenario.reward.params
        return np.array([p.get("target_x", 0.0), p.get("target_y", 0.0), p.get("target_z", 0.0)])

    @property
    def fixed_joints(self) -> dict[str, float]:
        """The joints welded at a constant angle [rad] (``plant.fixed_joints``)."""
        return dict(self.transitions.fixed_joints)

    def joint_angles(self, plant_states: np.ndarray) -> dict[str, np.ndarray]:
        """Angles [rad] by joint name of plant states ``(..., nx)``, fixed joints included."""
        x = np.asarray(plant_states, dtype=float)
        angles = {j: x[..., i] for j, i in self.plant_handle.position_index.items()}
        for j, value in self.transitions.fixed_joints.items():
            angles[j] = np.full(x.shape[:-1], value)
        return angles

    def right_hand_position(self, plant_states: np.ndarray) -> np.ndarray:
        """``(..., 3)`` right-hand centre [m] of plant states ``(..., nx)``."""
        return right_hand_position(self.joint_angles(plant_states))

    def hand_distance(self, plant_states: np.ndarray) -> np.ndarray:
        """``(...)`` distance [m] from the right hand to the target (the reward's ``d``)."""
        return np.linalg.norm(self.right_hand_position(plant_states) - self.target, axis=-1)

    # ------------------------------------------------------------------ reward
    def control_cost(self, plant_states: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """``(N, T)`` control cost ``c_t`` of the scenario's reward (uncapped)."""
        data = self.plant_step_data(plant_states, commands)
        if self.scenario.reward.name == "humanoid_reach_torque":
            return torque_control_cost(data)
        return angle_control_cost(data)

    # ------------------------------------------------- model-based learning (ch. 10)
    def _observed(self, quantity: str) -> dict[str, int]:
        return {
            e.joint: k for k, e in enumerate(self.scenario.observation) if e.quantity == quantity
        }

    @property
    def state_low(self) -> np.ndarray:
        """``(ds,)`` lower bounds of the observation: the joint stops for angles (the
        action box widened by its 0.1 rad margin), ``-inf`` for velocities."""
        return self._state_bounds(self.action_low, -0.1, -np.inf)

    @property
    def state_high(self) -> np.ndarray:
        """``(ds,)`` upper bounds of the observation (see :attr:`state_low`)."""
        return self._state_bounds(self.action_high, 0.1, np.inf)

    def _state_bounds(self, box: np.ndarray, margin: float, free: float) -> np.ndarray:
        out = np.full(self.observation_dim, free)
        for j, k in self._observed("position").items():
            if j in self._command_joints:
                out[k] = box[self._command_joints.index(j)] + margin
        return out

    def sample_uniform_state(self, rng: np.random.Generator, speed=0.0) -> np.ndarray:
        """A plant state ``[q; v]`` with every commanded joint's angle uniform on its action
        range and its velocity uniform on ``[-speed, speed]`` [rad/s]; the other joints at
        their start angles and at rest.

        §10.3.2.2 collects M-PGPE's data from start states "uniform over S"; the book bounds
        neither S nor the velocities. We take the targets' box for the angles; ``speed = 0``
        (the default) starts at rest. ``speed`` is a number or one half-width per commanded
        joint. Pass as ``rollout(..., initial_state_sampler=FunctionSampler(...))``
        (:class:`statrl_drake.rollout.FunctionSampler`, with :func:`functools.partial` for
        a non-zero ``speed``). Random numbers, in order: the
        angles, then the velocities (only when some ``speed > 0``).
        """
        half = np.broadcast_to(np.asarray(speed, dtype=float), (len(self._command_joints),))
        if not np.all(np.isfinite(half) & (half >= 0)):
            raise ValueError(f"speed must be finite and >= 0, got {speed!r}")
        x = self.plant_handle.default_state.copy()
        for entry in self.scenario.initial_state:
            x[self.plant_handle.position_index[entry.joint]] = entry.position[0]
            x[self.plant_handle.velocity_index[entry.joint]] = entry.velocity[0]
        angles = rng.uniform(self.action_low, self.action_high)
        speeds = rng.uniform(-half, half) if np.any(half > 0) else np.zeros_like(half)
        for j, value, v in zip(self._command_joints, angles, speeds, strict=True):
            x[self.plant_handle.position_index[j]] = value
            x[self.plant_handle.velocity_index[j]] = v
        return x

    # ------------------------------------------------------------------ policy
    def linear_policy(
        self, theta: np.ndarray | None = None, *, bias: bool = False
    ) -> DeterministicLinearPolicy:
        """The book's deterministic linear policy ``a = theta^T phi(s)``, ``phi(s) = s``.

        ``theta`` has ``ds x da`` entries (``4 x 2 = 8`` for 2 joints, ``18 x 9 = 162`` for
        9), row-major; zeros by default. ``bias=True`` appends a constant to ``phi`` (one
        more row of ``theta``), which the book does not use.
        """
        features = LinearStateFeatures(self.observation_dim)
        if bias:
            features = FeatureConcat([features, ConstantFeature()])
        return DeterministicLinearPolicy(features, self.action_dim, theta)


@register_task("humanoid_2dof")
class HumanoidReach2Dof(HumanoidReach):
    """Reaching with the right shoulder pitch and right elbow pitch only (§9.3.3.2).

    See :class:`HumanoidReach` for the common sections. Here:

    **Observation.** ``(q_rsp, q_rep, qdot_rsp, qdot_rep)`` [rad, rad/s]: right shoulder
    pitch and right elbow pitch (the book's "4-dimensional" state of §10.3.2.2).

    **Action.** Their target angles, in ``[-1.0, 3.0] x [0.0, 2.5]`` rad.

    **Dynamics.** "The body of the robot is fixed": the other 7 joints are welded at their
    start angles (``plant.fixed_joints``), so the plant has 2 degrees of freedom. Holding
    them with the PD law instead (``held_joints``) lets the arm's reaction sway the waist
    by 0.02 rad in an ordinary reach and the torso by up to 0.16 rad under random policies.

    **Target.** ``(0.477, -0.244, 1.086)`` m, in front of and above the right hand, 0.55 m
    from its start position: the hand's position at shoulder pitch 0.7 rad and elbow
    1.0 rad, so reachable with the two joints (holding it there, the PD law's gravity sag
    leaves the hand about 0.01 m short).
    """

    scenario_name = "humanoid_2dof"


@register_task("humanoid_9dof")
class HumanoidReach9Dof(HumanoidReach):
    """Reaching with all 9 upper-body joints (§9.3.3.3).

    See :class:`HumanoidReach` for the common sections. Here:

    **Observation.** The 9 angles [rad] then the 9 angular velocities [rad/s], in the book's
    order (:data:`JOINTS`).

    **Action.** The 9 target angles.

    **Target.** ``(0.506, 0.243, 0.975)`` m, in front of the left shoulder ("far left"
    in §10.3.2.3): the hand's position at waist yaw 0.5, torso roll 0.2, torso pitch 0.3,
    right shoulder pitch 1.0, roll -0.3 and elbow 0.6 rad; 0.71 m from the hand's start
    position. With the torso upright the right arm alone gets no closer than 0.18 m
    (within the action box, ``exp(-1.8) = 0.17`` of the distance reward), so the torso must
    turn, lean and bend.
    """

    scenario_name = "humanoid_9dof"


@register_task("humanoid_4dof")
class HumanoidReach4Dof(HumanoidReach):
    """Reaching with right shoulder pitch and roll, right elbow pitch and waist yaw: the
    4-joint robot of §11.3.2 (the other 5 joints welded at the start pose); see
    ``systems/humanoid_4dof.yaml`` and :class:`HumanoidReach` for the common sections."""

    scenario_name = "humanoid_4dof"


@register_task("humanoid_2dof_noisy")
class HumanoidReach2DofNoisy(HumanoidReach2Dof):
    """:class:`HumanoidReach2Dof` with the noise and reward constants of §10.3.2.

    Every target angle is disturbed, per joint and decision, by ``N(0, (3 deg)^2)`` with
    probability 0.6 and ``N(-5 deg, (3 deg)^2)`` with probability 0.4 (the scenario's
    ``actions.actuator_noise``). The noise belongs to the plant: ``Episodes.actions`` holds
    the policy's clipped targets and the control cost is computed from them. Reward
    ``exp(-10 d) - 0.000005 min(c, 10^6)``.
    """

    scenario_name = "humanoid_2dof_noisy"


@register_task("humanoid_9dof_noisy")
class HumanoidReach9DofNoisy(HumanoidReach9Dof):
    """:class:`HumanoidReach9Dof` with the noise and reward constants of §10.3.2 (see
    :class:`HumanoidReach2DofNoisy`)."""

    scenario_name = "humanoid_9dof_noisy"


class RandomTargetPolicy(ParameterFree):
    """Targets drawn uniformly around the current angles: ``a_i ~ U[q_i - w, q_i + w]``.

    The random data collection of §10.3.2.2 (``w`` = 5 in the book's degrees, the default
    here in radians). Stochastic with the uniform density; no parameters.

    Parameters
    ----------
    env : HumanoidReach
        The task; its observation must contain the commanded joints' angles.
    half_width : float
        ``w`` [rad].
    """

    stochastic = True
    discrete = False

    def __init__(self, env: HumanoidReach, half_width: float = math.radians(5.0)) -> None:
        if not (math.isfinite(half_width) and half_width > 0):
            raise ValueError(f"half_width must be positive, got {half_width}")
        observed = env._observed("position")
        missing = [j for j in env.command_joints if j not in observed]
        if missing:
            raise ValueError(f"{env.name}: the observation lacks the angles of {missing}")
        self.index = np.array([observed[j] for j in env.command_joints])
        self.half_width = float(half_width)
        self.action_dim = len(self.index)

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        q = np.asarray(states, dtype=float)[:, self.index]
        return q + rng.uniform(-self.half_width, self.half_width, size=q.shape)

    def log_prob(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        d = np.asarray(actions, dtype=float) - np.asarray(states, dtype=float)[:, self.index]
        inside = np.all(np.abs(d) <= self.half_width, axis=1)
        return np.where(inside, -self.action_dim * math.log(2.0 * self.half_width), -np.inf)
