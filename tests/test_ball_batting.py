"""The ball-batting robot of book §5.3 on Drake: contact, carry, joint stops, determinism."""

import math

import numpy as np
import pytest
from _helpers import OneParameterPolicy

from statrl_drake.drake import make_env
from statrl_drake.drake.ball_batting import BallBatting, ball_batting_features, ballistic_carry
from statrl_drake.drake.env import add_plant
from statrl_drake.policies import UniformPolicy


class Switch(OneParameterPolicy):
    """Swing (action 1) while phi1 >= threshold ``params[0]``, then flick the bat (action 0)."""

    n_actions = 2

    def probabilities(self, states):
        s = np.atleast_2d(states)
        flick = s[:, 0] < self._p[0]
        return np.column_stack([flick, ~flick]).astype(float)


@pytest.fixture(scope="module")
def env():
    return make_env("ball_batting", frame_period=0.0075)


def test_task_and_features_follow_the_book(env):
    assert isinstance(env, BallBatting) and env.n_actions == 2 and env.state_dim == 4
    np.testing.assert_allclose(env.action_values, [[50.0, -35.0], [-50.0, 10.0]])
    assert env.control_period == pytest.approx(10 * env.scenario.plant.time_step)
    assert env.scenario.plant.time_step == pytest.approx(0.0075)
    features = ball_batting_features()
    assert features.n_features == 110
    kernel = features.state_features.parts[0]
    assert kernel.centers.shape == (54, 4) and kernel.sigma == pytest.approx(3 * math.pi / 2)
    ep = env.rollout(UniformPolicy(2), 1, 2, np.random.default_rng(0))
    np.testing.assert_allclose(ep.states[0, 0], [math.pi / 4, 0.0, 0.0, 0.0], atol=1e-12)


def test_joint_stops_hold_and_noise_has_variance_3(env):
    ep, info = env.rollout_with_info(UniformPolicy(2), 30, 10, np.random.default_rng(1))
    phi1, phi2 = ep.states[..., 0], ep.states[..., 2]
    for _, frames in info.frames:
        obs = env.observe(frames)
        phi1, phi2 = np.append(phi1, obs[:, 0]), np.append(phi2, obs[:, 2])
    tol = 1e-3
    assert phi1.min() > -tol and phi1.max() < math.pi / 4 + tol
    assert phi2.min() > -math.pi / 4 - tol and phi2.max() < math.pi / 4 + tol
    noise = info.commands - env.action_values[ep.actions[..., 0]]
    assert noise.var() == pytest.approx(3.0, rel=0.25)


def test_reward_is_paid_once_and_positive_for_a_forward_strike(env):
    ep, info = env.rollout_with_info(Switch(0.3), 4, 10, np.random.default_rng(2))
    for n in range(4):
        paid = np.flatnonzero(ep.rewards[n])
        assert paid.size == 1
        at_rest = env.ball_at_rest(info.states[n])
        assert at_rest[: paid[0] + 1].all() and not at_rest[paid[0] + 1]
        assert ep.rewards[n, paid[0]] > 0.5
    never = env.rollout(Switch(1.0), 2, 10, np.random.default_rng(2))  # flicks from the start
    assert np.all(never.rewards == 0.0)


def test_ballistic_carry_agrees_with_the_simulated_flight(env):
    ep, info = env.rollout_with_info(Switch(0.3), 3, 10, np.random.default_rng(3))
    checked = 0
    for n, (_, frames) in enumerate(info.frames):
        p, _ = env.ball_state(frames)
        landed = np.flatnonzero(p[:, 2] <= 0.04)
        if landed.size == 0:
            continue
        i = landed[0]
        # Linear interpolation to the frame where the ball's bottom reaches the ground.
        f = (p[i - 1, 2] - 0.04) / (p[i - 1, 2] - p[i, 2])
        x_land = p[i - 1, 0] + f * (p[i, 0] - p[i - 1, 0]) - env.ball_rest[0]
        assert ep.rewards[n].sum() == pytest.approx(x_land, abs=0.05)
        checked += 1
    assert checked >= 1
    # The formula itself: a ball thrown level from 0.3 m at 2 m/s.
    t = math.sqrt(2 * 0.26 / 9.81)
    assert ballistic_carry(np.array([0.1, 0, 0.3]), np.array([2.0, 0, 0]), 0.1) == pytest.approx(
        2.0 * t
    )


def test_the_ball_leaves_the_pin_only_after_arm_contact(env):
    """Step the plant 7.5 ms at a time and read Drake's contact results."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    handle = add_plant(builder, env.scenario)
    plant = handle.plant
    diagram = builder.Build()
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    arm = {plant.GetBodyByName(n).index() for n in ("link1", "link2")}
    ball = plant.GetBodyByName("ball").index()
    x = env.sample_initial_plant_state(np.random.default_rng(0))
    handle.set_state(context, x)
    torque = plant.get_actuation_input_port()
    touched_at = left_at = None
    for k in range(1, 81):
        phi1 = plant.GetPositionsAndVelocities(plant_context)[handle.position_index["shoulder"]]
        torque.FixValue(plant_context, [-50.0, 10.0] if phi1 >= 0.3 else [50.0, -35.0])
        sim.AdvanceTo(k * 0.0075)
        results = plant.get_contact_results_output_port().Eval(plant_context)
        pairs = [
            results.point_pair_contact_info(i) for i in range(results.num_point_pair_contacts())
        ]
        if touched_at is None and any(
            {c.bodyA_index(), c.bodyB_index()} & arm and ball in (c.bodyA_index(), c.bodyB_index())
            for c in pairs
        ):
            touched_at = k
        state = np.array(plant.GetPositionsAndVelocities(plant_context))
        if left_at is None and not env.ball_at_rest(state):
            left_at = k
    assert touched_at is not None and left_at is not None
    assert left_at >= touched_at


def test_rollouts_are_deterministic_per_seed(env):
    a = env.rollout(UniformPolicy(2), 3, 10, np.random.default_rng(9))
    b = env.rollout(UniformPolicy(2), 3, 10, np.random.default_rng(9))
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.rewards, b.rewards)
    c = env.rollout(UniformPolicy(2), 3, 10, np.random.default_rng(10))
    assert not np.array_equal(a.states, c.states)


def test_gym_bridge_pays_the_carry_once():
    pytest.importorskip("gymnasium")
    from statrl_drake.drake.gym import make_gym_env

    gym_env = make_gym_env("ball_batting")
    obs, _ = gym_env.reset(seed=0)
    rewards = []
    for _ in range(10):
        obs, r, terminated, truncated, _ = gym_env.step(0 if obs[0] < 0.3 else 1)
        rewards.append(r)
    assert truncated and np.count_nonzero(rewards) == 1 and max(rewards) > 0.5


def test_plain_env_of_the_scenario_explains_the_reward():
    from statrl_drake.drake.env import DrakeEnv

    env = DrakeEnv("ball_batting")
    with pytest.raises(NotImplementedError, match="make_env"):
        env.rollout(UniformPolicy(2), 1, 2, np.random.default_rng(0))
