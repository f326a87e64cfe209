"""The CB-i humanoid reaching tasks (§9.3.3): model, PD control, reward, engine, recording."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from statrl_drake.drake.env import DrakeEnv, add_plant
from statrl_drake.drake.humanoid import (
    JOINTS,
    HumanoidReach,
    right_hand_position,
)
from statrl_drake.drake.meshcat import embedded_commands, external_script_urls, record
from statrl_drake.drake.scenario import (
    HeldJoint,
    JointInitial,
    ObservationEntry,
    PdGains,
    ScenarioError,
    load_scenario,
)
from statrl_drake.drake.tasks import TASKS, make_env
from statrl_drake.features import LinearStateFeatures
from statrl_drake.policies import DeterministicLinearPolicy
from statrl_drake.rollout import FunctionSampler

DEG = 180.0 / math.pi


@pytest.fixture(scope="module")
def env2():
    return make_env("humanoid_2dof")


@pytest.fixture(scope="module")
def env9():
    return make_env("humanoid_9dof")


def drake_plant(scenario):
    """The scenario's MultibodyPlant and a context of it (for Drake's own kinematics)."""
    handle = add_plant(DiagramBuilder(), scenario)
    return handle, handle.plant.CreateDefaultContext()


def targets_policy(env, targets):
    """``a = targets`` at every step: the linear policy with a constant feature only."""
    policy = env.linear_policy(bias=True)
    theta = np.zeros((env.observation_dim + 1, env.action_dim))
    theta[-1] = targets
    policy.params = theta.ravel()
    return policy


def box(env):
    return np.asarray(env.scenario.actions.low), np.asarray(env.scenario.actions.high)


# ------------------------------------------------------------------- model
def test_tasks_are_registered_with_the_book_sizes(env2, env9):
    assert TASKS["humanoid_2dof"] is type(env2) and TASKS["humanoid_9dof"] is type(env9)
    assert (env2.observation_dim, env2.action_dim) == (4, 2)
    assert (env9.observation_dim, env9.action_dim) == (18, 9)
    assert env2.linear_policy().n_params == 8 and env9.linear_policy().n_params == 162
    assert env9.command_joints == JOINTS
    assert env2.command_joints == ("right_shoulder_pitch", "right_elbow_pitch")
    for env in (env2, env9):
        assert env.horizon == 100 and not env.discrete
        for act in env.scenario.actuators:
            expected = (200.0, 10.0) if "elbow" in act.joint else (2000.0, 100.0)
            assert (act.pd.kp, act.pd.kd) == expected
        reward = env.scenario.reward.params
        assert (reward["distance_scale"], reward["cost_weight"], reward["cost_cap"]) == (
            10.0,
            0.0005,
            10000.0,
        )


def test_urdf_mass_joints_and_the_action_box_inside_the_limits(env9):
    handle, context = drake_plant(env9.scenario)
    plant = handle.plant
    robot = plant.GetModelInstanceByName("cbi")
    assert plant.CalcTotalMass(context, [robot]) == pytest.approx(85.0)
    assert plant.num_positions() == 9
    low, high = box(env9)
    for k, name in enumerate(JOINTS):
        joint = plant.GetJointByName(name)
        assert type(joint).__name__ == "RevoluteJoint"
        np.testing.assert_allclose(joint.position_lower_limits(), low[k] - 0.1)
        np.testing.assert_allclose(joint.position_upper_limits(), high[k] + 0.1)


def test_start_pose_is_upright_with_the_arms_down(env2, env9):
    x9 = env9.sample_initial_plant_state(np.random.default_rng(0))
    angles = env9.joint_angles(x9)
    assert np.all(x9[9:] == 0.0)
    assert [float(angles[j]) for j in JOINTS] == [0.0, 0.1, 0.3, 0.0, 0.1, 0.3, 0.0, 0.0, 0.0]
    x2 = env2.sample_initial_plant_state(np.random.default_rng(1))
    np.testing.assert_array_equal(env2.observe(x2), [0.0, 0.3, 0.0, 0.0])
    hand = env9.right_hand_position(x9)
    np.testing.assert_allclose(env2.right_hand_position(x2), hand)
    assert hand[2] < 0.75 and abs(hand[1] + 0.25) < 0.01  # hanging beside the right hip


def test_hand_kinematics_match_drake(env9):
    """The numpy forward kinematics equal Drake's pose of the right_hand body."""
    handle, context = drake_plant(env9.scenario)
    plant = handle.plant
    hand = plant.GetBodyByName("right_hand")
    low, high = box(env9)
    qs = np.random.default_rng(0).uniform(low - 0.1, high + 0.1, (25, 9))
    for q_book in qs:
        x = np.zeros(18)
        for k, name in enumerate(JOINTS):
            x[handle.position_index[name]] = q_book[k]
        plant.SetPositions(context, x[:9])
        expected = plant.EvalBodyPoseInWorld(context, hand).translation()
        np.testing.assert_allclose(env9.right_hand_position(x), expected, atol=1e-12)


def test_target_ball_in_the_plant_is_the_reward_target(env2, env9):
    for env in (env2, env9):
        handle, context = drake_plant(env.scenario)
        ball = handle.plant.GetBodyByName("target")
        position = handle.plant.EvalBodyPoseInWorld(context, ball).translation()
        np.testing.assert_allclose(position, env.target)


def test_targets_reachable_with_the_two_joints_not_with_the_arm_alone(env2, env9):
    # 2 joints: the hand's position at shoulder pitch 0.7, elbow 1.0 is the target.
    x2 = np.array([0.7, 1.0, 0.0, 0.0])
    assert env2.hand_distance(x2) < 1e-3
    # 9 joints: a grid over the right arm's action box, torso upright, stays 0.18 m away.
    low, high = box(env9)
    grid = np.stack(np.meshgrid(*[np.linspace(low[k], high[k], 25) for k in range(3)]), -1)
    angles = {j: np.zeros(grid.shape[:-1]) for j in JOINTS}
    for k, name in enumerate(JOINTS[:3]):
        angles[name] = grid[..., k]
    distance = np.linalg.norm(right_hand_position(angles) - env9.target, axis=-1)
    assert distance.min() > 0.17
    x9 = np.zeros(18)
    for k, value in enumerate([1.0, -0.3, 0.6, 0.0, 0.1, 0.3, 0.5, 0.2, 0.3]):
        x9[env9.plant_handle.position_index[JOINTS[k]]] = value
    assert env9.hand_distance(x9) < 1e-3


# -------------------------------------------------------------- PD control
def test_pd_step_settles_at_the_gravity_equilibrium(env2):
    """A step of the targets to (0.7, 1.0) rad: within 0.5 s the arm settles where the PD
    torque balances gravity, ``Kp (a - q) + tau_g(q) = 0``, a few mrad below the target."""
    targets = np.array([0.7, 1.0])
    episodes, info = env2.rollout_with_info(
        targets_policy(env2, targets), 1, 20, np.random.default_rng(0)
    )
    q, v = episodes.states[0, :, :2], episodes.states[0, :, 2:]
    assert np.all(np.abs(v[10:]) < 1e-3)
    handle, context = drake_plant(env2.scenario)
    handle.plant.SetPositions(context, info.states[0, -1, :2])
    tau_g = handle.plant.CalcGravityGeneralizedForces(context)
    kp = np.array([2000.0, 200.0])
    np.testing.assert_allclose(kp * (targets - q[-1]) + tau_g, 0.0, atol=0.05)
    assert 1e-4 < np.abs(targets - q[-1]).max() < 0.03


def test_targets_at_the_start_pose_keep_the_robot_at_rest(env9):
    x0 = env9.sample_initial_plant_state(np.random.default_rng(0))
    start = env9.observe(x0)[:9]
    episodes, info = env9.rollout_with_info(
        targets_policy(env9, start), 1, 40, np.random.default_rng(0)
    )
    assert np.abs(episodes.states[0, :, :9] - start).max() < 0.01  # the elbows' gravity sag
    assert np.abs(episodes.states[0, -10:, 9:]).max() < 1e-4
    np.testing.assert_array_equal(info.commands[0], np.tile(start, (40, 1)))


def test_joint_limits_hold_under_extreme_targets(env9):
    """Targets of +-1000 rad, switching sign every step or at random: clipped to the box,
    and the joints stay inside the URDF stops (enforced by the discrete plant)."""
    handle, _ = drake_plant(env9.scenario)
    low = np.array([handle.plant.GetJointByName(j).position_lower_limits()[0] for j in JOINTS])
    high = np.array([handle.plant.GetJointByName(j).position_upper_limits()[0] for j in JOINTS])
    policy = env9.linear_policy()
    sampler = FunctionSampler(lambda rng: 1000.0 * rng.normal(size=policy.n_params))
    episodes, info = env9.rollout_with_info(
        policy, 3, 60, np.random.default_rng(0), param_sampler=sampler
    )
    q = episodes.states[..., :9]
    assert np.all(q >= low - 0.005) and np.all(q <= high + 0.005)
    a_low, a_high = box(env9)
    assert np.all(info.commands >= a_low) and np.all(info.commands <= a_high)
    assert np.abs(episodes.actions).max() > 100.0  # the raw actions were extreme
    # Both ends of the box reached: the extremes were really commanded.
    assert np.isclose(info.commands, a_low).any() and np.isclose(info.commands, a_high).any()


def _random_linear_rollout(env2, seed: int):
    """Two 30-step episodes of the 2-joint task's linear policy, each with its own standard
    normal parameters: ``(episodes, info)``."""
    return env2.rollout_with_info(
        env2.linear_policy(),
        2,
        30,
        np.random.default_rng(seed),
        param_sampler=FunctionSampler(lambda r: r.normal(size=8)),
    )


def test_two_joint_variant_keeps_the_rest_of_the_body_still(env2):
    """The 7 other joints are welded at the start angles: the plant has 2 degrees of
    freedom, and the left hand and head do not move while the right arm swings."""
    assert env2.plant_state_names == (
        "right_shoulder_pitch_q",
        "right_elbow_pitch_q",
        "right_shoulder_pitch_v",
        "right_elbow_pitch_v",
    )
    _, info = _random_linear_rollout(env2, seed=0)
    assert np.ptp(info.states[..., 0]) > 0.5  # the arm moved
    handle, context = drake_plant(env2.scenario)
    plant = handle.plant
    poses = []
    for x in info.states.reshape(-1, 4):
        plant.SetPositions(context, x[:2])
        poses.append(
            [
                plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(b)).translation()
                for b in ("left_hand", "torso", "right_shoulder_link")
            ]
        )
    poses = np.array(poses)
    np.testing.assert_allclose(poses, np.broadcast_to(poses[0], poses.shape), atol=1e-12)
    assert env2.fixed_joints["torso_pitch"] == 0.0 and env2.fixed_joints["left_elbow_pitch"] == 0.3


def test_held_joints_alternative_holds_the_body_by_pd(env2):
    """``held_joints`` instead of welds: the same reach, the held joints sway slightly."""
    s = load_scenario("humanoid_2dof")
    fixed = dict(s.plant.fixed_joints)
    s.plant.fixed_joints = {}
    s.held_joints = [
        HeldJoint(j, angle, PdGains(200.0, 10.0) if "elbow" in j else PdGains(2000.0, 100.0))
        for j, angle in fixed.items()
    ]
    s.initial_state += [JointInitial(j, [a, a], [0.0, 0.0]) for j, a in fixed.items()]
    # The hand's position depends on the held joints, which then sway: the reward needs
    # them observed (a scenario that reads an unobserved joint is refused at load).
    with pytest.raises(ScenarioError, match="right_shoulder_roll, quantity: position"):
        HumanoidReach(s)
    s.observation += [ObservationEntry(j, "position") for j in fixed]
    held = HumanoidReach(s)
    targets = np.array([0.7, 1.0])
    _, info = held.rollout_with_info(targets_policy(held, targets), 1, 20, np.random.default_rng(0))
    _, welded = env2.rollout_with_info(
        targets_policy(env2, targets), 1, 20, np.random.default_rng(0)
    )
    index = [held.plant_handle.position_index[j] for j in fixed]
    sway = np.abs(info.states[0][:, index] - list(fixed.values())).max()
    assert 1e-3 < sway < 0.05
    np.testing.assert_allclose(
        held.right_hand_position(info.states[0, -1]),
        env2.right_hand_position(welded.states[0, -1]),
        atol=0.02,
    )


def _two_joint_variant(time_step: float, pd_damping: str) -> HumanoidReach:
    s = load_scenario("humanoid_2dof")
    s.plant.time_step, s.plant.pd_damping = time_step, pd_damping
    s.simulator.accuracy, s.simulator.max_step_size = 1e-7, 0.01
    return HumanoidReach(s)


def test_pd_damping_in_the_joint_is_the_same_law():
    """On a continuous plant (RK3, accuracy 1e-7) the D term as joint damping gives the same
    trajectory as the D term in the controller. On the 10 ms discrete plant the joint's
    implicit damping stays within 0.04 rad of it; the controller's explicit D term is
    unstable there and swings the arm at over 50 rad/s (why the scenarios use ``joint``)."""
    targets = np.array([0.7, 1.0])
    runs = {}
    for time_step in (0.0, 0.01):
        for mode in ("controller", "joint"):
            env = _two_joint_variant(time_step, mode)
            policy = targets_policy(env, targets)
            runs[time_step, mode] = env.rollout(policy, 1, 8, np.random.default_rng(0)).states[0]
    reference = runs[0.0, "controller"]
    assert np.abs(reference[-1, :2] - reference[0, :2]).max() > 0.3
    np.testing.assert_allclose(runs[0.0, "joint"], reference, atol=1e-5)
    np.testing.assert_allclose(runs[0.01, "joint"][:, :2], reference[:, :2], atol=0.04)
    assert np.abs(runs[0.01, "controller"][:, 2:]).max() > 50.0


# ------------------------------------------------------------------ reward
def test_reward_equals_the_formula_at_known_configurations(env9):
    """Rewards from the engine's logs against exp(-10 d) - 0.0005 min(c, 10000), with d from
    Drake's kinematics and c summed by hand (degrees squared)."""
    handle, context = drake_plant(env9.scenario)
    plant = handle.plant
    rng = np.random.default_rng(3)
    low, high = box(env9)
    states = np.zeros((1, 4, 18))
    for t in range(4):
        q = rng.uniform(low, high)
        for k, name in enumerate(JOINTS):
            states[0, t, handle.position_index[name]] = q[k]
            states[0, t, handle.velocity_index[name]] = rng.normal()
    commands = np.zeros((1, 3, 9))
    commands[0, 0] = [states[0, 0, handle.position_index[j]] + 0.01 for j in JOINTS]  # tiny c
    commands[0, 1] = rng.uniform(low, high)  # large c: capped
    commands[0, 2] = [states[0, 2, handle.position_index[j]] for j in JOINTS]  # c = 0
    rewards = env9.compute_rewards(states, commands)
    hand = plant.GetBodyByName("right_hand")
    for t in range(3):
        plant.SetPositions(context, states[0, t + 1, :9])
        d = np.linalg.norm(plant.EvalBodyPoseInWorld(context, hand).translation() - env9.target)
        c = sum(
            ((commands[0, t, k] - states[0, t, handle.position_index[j]]) * DEG) ** 2
            for k, j in enumerate(JOINTS)
        )
        assert rewards[0, t] == pytest.approx(math.exp(-10 * d) - 0.0005 * min(c, 10000.0))
    assert rewards[0, 0] == pytest.approx(
        math.exp(-10 * env9.hand_distance(states[0, 1])) - 0.0005 * 9 * (0.01 * DEG) ** 2
    )
    assert env9.control_cost(states, commands)[0, 1] > 10000.0  # the cap applied


def test_rollout_rewards_are_distance_and_cost_of_the_logs(env2):
    episodes, info = _random_linear_rollout(env2, seed=4)
    d = env2.hand_distance(info.states[:, 1:])
    q = info.states[:, :-1, :2]
    c = np.sum(((info.commands - q) * DEG) ** 2, axis=-1)
    np.testing.assert_allclose(episodes.rewards, np.exp(-10 * d) - 0.0005 * np.minimum(c, 1e4))


def test_torque_cost_variant():
    """``humanoid_reach_torque``: c = sum of squared PD torques at the decision instant."""
    s = load_scenario("humanoid_2dof")
    s.reward.name = "humanoid_reach_torque"
    env = HumanoidReach(s)
    x = np.array([[[0.2, 0.5, 1.0, -1.0], [0.3, 0.6, 0.0, 0.0]]])  # (q_sp, q_e, v_sp, v_e)
    a = np.array([[[0.21, 0.4]]])
    tau = np.array([2000 * (0.21 - 0.2) - 100 * 1.0, 200 * (0.4 - 0.5) - 10 * (-1.0)])
    assert np.sum(tau**2) == pytest.approx(6500.0)
    d = env.hand_distance(x[0, 1])
    np.testing.assert_allclose(env.control_cost(x, a), [[6500.0]])
    np.testing.assert_allclose(env.compute_rewards(x, a), [[math.exp(-10 * d) - 0.0005 * 6500]])


# ------------------------------------------------------------------ engine
def test_pgpe_parameters_per_episode_and_determinism(env9):
    """A PGPE-style sampler draws theta per episode; Episodes.policy_params holds the draws,
    and each episode's actions are theta^T s of its states. Same seed, same episodes."""
    policy = env9.linear_policy()
    eta, tau = np.random.default_rng(0).normal(size=162), np.ones(162)

    sampler = FunctionSampler(lambda rng: eta + tau * rng.normal(size=162))

    a = env9.rollout(policy, 3, 20, np.random.default_rng(7), param_sampler=sampler)
    b = env9.rollout(policy, 3, 20, np.random.default_rng(7), param_sampler=sampler)
    c = env9.rollout(policy, 3, 20, np.random.default_rng(8), param_sampler=sampler)
    assert a.policy_params.shape == (3, 162)
    for name in ("states", "actions", "rewards", "policy_params"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.allclose(a.policy_params, c.policy_params)
    assert len({tuple(p[:3]) for p in a.policy_params}) == 3
    for k in range(3):
        theta = a.policy_params[k].reshape(18, 9)
        np.testing.assert_allclose(a.actions[k], a.states[k, :-1] @ theta, rtol=1e-12)
    assert a.logp_behavior is None  # deterministic policy, no action noise
    assert np.all(np.isfinite(a.rewards)) and np.all(a.rewards <= 1.0)


def test_process_pool_builds_the_task_class():
    from statrl_drake.drake.pool import RolloutPool

    env = make_env("humanoid_2dof")
    policy = env.linear_policy()
    sampler = FunctionSampler(_normal_8)
    serial = env.rollout(policy, 4, 15, np.random.default_rng(9), param_sampler=sampler)
    with RolloutPool("humanoid_2dof", n_workers=2) as pool:
        pooled = pool.rollout(policy, 4, 15, np.random.default_rng(9), param_sampler=sampler)
    np.testing.assert_array_equal(serial.rewards, pooled.rewards)


def _normal_8(rng):
    return rng.normal(size=8)


# -------------------------------------------------------------- bad inputs
def test_wrong_action_or_state_dimension_is_a_clear_error(env2):
    with pytest.raises(ValueError, match="action_dim=9, the actuators need 2"):
        env2.rollout(
            DeterministicLinearPolicy(LinearStateFeatures(4), 9), 1, 5, np.random.default_rng(0)
        )
    with pytest.raises(ValueError, match="dimension 4"):
        env2.rollout(
            DeterministicLinearPolicy(LinearStateFeatures(18), 2), 1, 5, np.random.default_rng(0)
        )
    with pytest.raises(ValueError, match="a row of 7 entries, the policy has 8 parameters"):
        env2.rollout(
            env2.linear_policy(),
            1,
            5,
            np.random.default_rng(0),
            param_sampler=FunctionSampler(lambda r: np.ones(7)),
        )


def test_a_plain_drake_env_of_the_scenario_gives_the_tasks_rewards(env2):
    # The control cost needs the angles at the decision instant; StepData carries both
    # states of a transition, so the scenario file alone makes the task.
    policy = env2.linear_policy(np.random.default_rng(3).standard_normal(8))
    plain = DrakeEnv("humanoid_2dof").rollout(policy, 2, 6, np.random.default_rng(0))
    task = env2.rollout(policy, 2, 6, np.random.default_rng(0))
    np.testing.assert_array_equal(plain.rewards, task.rewards)
    assert np.ptp(task.rewards) > 0


def test_inconsistent_scenarios_are_scenario_errors():
    s = load_scenario("humanoid_2dof")
    s.reward.params = dict(s.reward.params, target_x=0.1)
    with pytest.raises(ScenarioError, match="welded at"):
        HumanoidReach(s)
    s = load_scenario("humanoid_2dof")
    s.plant.fixed_joints = dict(s.plant.fixed_joints, right_elbow_pitch=0.3)
    with pytest.raises(ScenarioError, match="actuators\\[1\\].joint.*fixed_joints"):
        HumanoidReach(s)
    s = load_scenario("humanoid_9dof")
    s.reward.name = "cos_angle"
    with pytest.raises(ScenarioError, match="reward.name"):
        HumanoidReach(s)
    s = load_scenario("humanoid_9dof")
    s.plant.fixed_joints = {"no_such_joint": 0.0}
    with pytest.raises(ScenarioError, match="no_such_joint"):
        HumanoidReach(s)


# --------------------------------------------------------------- recording
def test_recording_shows_robot_and_target_offline(tmp_path, env9):
    policy = env9.linear_policy()
    theta = np.random.default_rng(0).normal(size=162) * 0.1
    path = record(env9, policy, tmp_path / "humanoid.html", seed=0, horizon=20, params=theta)
    html = path.read_text()
    assert external_script_urls(html) == []
    commands = embedded_commands(html)
    assert sum(b"set_animation" in c for c in commands) == 1
    scene = b"".join(commands)
    for name in (b"right_forearm", b"torso", b"target"):
        assert name in scene
