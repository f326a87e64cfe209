"""The ball-balancing diagram of §8.3: PD tracking, rolling physics, falls, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform

from statrl_drake.drake.ball_balancing import (
    BallBalancing,
    ball_reward,
    book_policy,
    with_options,
)
from statrl_drake.drake.scenario import ScenarioError, load_scenario, systems_dir

BALL_RADIUS = load_scenario("ball_balancing").ball_on_tray.ball_radius
BOOK_REWARD = {"position_weight": 5.0, "velocity_weight": 1.0, "action_weight": 1.0, "width": 0.12}

G = 9.81


@pytest.fixture(scope="module")
def env():
    return BallBalancing()


def _ball_at(env, x_roll: float, x_pitch: float) -> np.ndarray:
    """A start state with the ball at rest at the given tray coordinates."""
    b = env._built
    plant = b["plant"]
    context = plant.CreateDefaultContext()
    X_WT = b["tray"].CalcPoseInWorld(context)
    plant.SetFreeBodyPose(context, b["ball"], X_WT @ RigidTransform([x_pitch, x_roll, BALL_RADIUS]))
    return np.array(plant.GetPositionsAndVelocities(context))


def test_pd_tracks_a_ramp(env):
    # 0.1 rad/s on both joints: the book's a_t + u adot_t is then the ramp itself.
    targets = 0.02 * np.arange(1, 11)[:, None] * np.ones((1, 2))
    _, _, info = env.simulate_targets(targets, x0=_ball_at(env, 0.0, 0.0))
    after = info.times >= 0.2  # the first period starts from rest
    error = np.abs(info.joints[after, :2] - info.desired[after, :2])
    assert error.max() < 2e-3  # rad, both joints
    np.testing.assert_allclose(info.desired[after, 2:], 0.1, atol=1e-12)


def test_ball_at_rest_on_the_level_tray_stays_at_rest(env):
    states, _, info = env.simulate_targets(np.zeros((20, 2)), x0=_ball_at(env, 0.0, 0.0))
    assert np.abs(states[:, [0, 2]]).max() < 1e-5  # m, over 4 s
    assert np.abs(states[:, [1, 3]]).max() < 1e-5  # m/s
    assert info.fell_at == -1
    # Off the centre (the compensation assumes the ball at the centre) the ball's weight
    # tilts the tray towards it by m g d / kp and it rolls away from the centre with
    # 5/7 g m g d / kp, d growing from 0.05 m: bounded by the drift at the start and end d.
    start = 0.05
    states, _, _ = env.simulate_targets(np.zeros((20, 2)), x0=_ball_at(env, start, start))
    kp = np.array([a.pd.kp for a in env.scenario.actuators])  # roll (wrist), pitch (elbow)
    drift = states[-1, [0, 2]] - start
    t = 4.0
    for d_lever, bound in ((start, "lower"), (states[-1, [0, 2]], "upper")):
        closed = 0.5 * 5 / 7 * G * (0.03 * G * d_lever / kp) * t**2
        assert np.all(drift >= 0.9 * closed) if bound == "lower" else np.all(drift <= closed)


@pytest.mark.parametrize("axis", [0, 1])
def test_a_tilted_tray_accelerates_the_ball_downhill(env, axis):
    tilt = 0.05
    targets = np.zeros((6, 2))
    targets[1:, axis] = tilt  # after 0.4 s the joint holds the tilt
    states, _, _ = env.simulate_targets(targets, x0=_ball_at(env, 0.0, 0.0))
    velocity = states[3:, 1 + 2 * axis]
    acceleration = np.diff(velocity) / env.control_period
    # Wrist roll +theta raises the tray's +y edge (the ball rolls to -x_roll); elbow pitch
    # +theta lowers its +x edge (to +x_pitch). A rolling solid ball: 5/7 g sin(theta).
    sign = -1.0 if axis == 0 else 1.0
    np.testing.assert_allclose(acceleration, sign * 5.0 / 7.0 * G * np.sin(tilt), rtol=0.05)
    other = states[:, 2 - 2 * axis]
    assert np.abs(other).max() < 2e-3


def test_pitch_axis_sign_flips_the_pitch_observation_only():
    flipped = BallBalancing(with_options(load_scenario("ball_balancing"), pitch_axis_sign=-1.0))
    targets = np.zeros((4, 2))
    targets[1:] = 0.05
    x0 = _ball_at(flipped, 0.0, 0.0)
    plain, _, _ = BallBalancing().simulate_targets(targets, x0=x0)
    states, _, _ = flipped.simulate_targets(targets, x0=x0)
    # With -1 a positive angle rolls the ball toward negative x on both axes.
    assert states[-1, 0] < -0.01 and states[-1, 2] < -0.01
    np.testing.assert_allclose(states[:, 2:], -plain[:, 2:], atol=1e-12)
    np.testing.assert_allclose(states[:, :2], plain[:, :2], atol=1e-12)
    # Starts are drawn in the observed coordinates: the same draws under both signs.
    a = flipped.rollout(book_policy(), 1, 1, np.random.default_rng(5)).states[0, 0]
    b = BallBalancing().rollout(book_policy(), 1, 1, np.random.default_rng(5)).states[0, 0]
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_the_ball_falls_off_and_the_episode_records_it(env):
    targets = np.zeros((10, 2))
    targets[1:, 0] = 0.3
    states, actions, info = env.simulate_targets(targets, x0=_ball_at(env, 0.0, 0.0))
    assert info.fell_at > 0
    assert np.hypot(states[info.fell_at + 1, 0], states[info.fell_at + 1, 2]) > 0.24
    assert np.hypot(states[info.fell_at, 0], states[info.fell_at, 2]) <= 0.24
    assert info.ball[-1, 2] < -0.5  # in the tray frame: far below the tray, it fell
    from statrl_drake.data import Episodes

    ep = Episodes(states[None], actions[None], np.zeros((1, 10)))
    rewards = env.subsystem_rewards(ep)
    assert np.all(rewards[:, 0, info.fell_at :] == 0.0)
    assert np.all(rewards[:, 0, : info.fell_at] > 0.0)


def test_rollouts_are_deterministic_per_seed(env):
    policy = book_policy()
    a = env.rollout(policy, 2, 5, np.random.default_rng(3))
    b = env.rollout(policy, 2, 5, np.random.default_rng(3))
    c = env.rollout(policy, 2, 5, np.random.default_rng(4))
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.actions, b.actions)
    assert not np.allclose(a.states, c.states)
    assert np.all(np.abs(a.states[:, 0, [0, 2]]) <= 0.05)  # the book's start range
    np.testing.assert_array_equal(a.states[:, 0, [1, 3]], 0.0)
    np.testing.assert_allclose(a.logp_behavior, _logp(policy, a))
    np.testing.assert_allclose(env.subsystem_rewards(a).sum(axis=0), a.rewards)


def _logp(policy, episodes):
    s = episodes.states[:, :-1].reshape(-1, 4)
    return policy.log_prob(s, episodes.actions.reshape(-1, 2)).reshape(episodes.rewards.shape)


def test_reward_is_the_books_formula():
    obs = np.array([0.1, -0.2, 0.0, 0.3])
    a = np.array([0.05, -0.1])
    r = ball_reward(obs, a, BOOK_REWARD)
    expected_roll = np.exp(-(5 * 0.01 + 0.04 + 0.0025) / (2 * 0.12**2))
    expected_pitch = np.exp(-(0.0 + 0.09 + 0.01) / (2 * 0.12**2))
    np.testing.assert_allclose(r, [expected_roll, expected_pitch])


def test_bad_scenarios_raise(tmp_path):
    text = (systems_dir() / "ball_balancing.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("interpolation: book", "interpolation: cubic"))
    with pytest.raises(ScenarioError, match="target_interpolator.interpolation"):
        load_scenario(bad)
    bad.write_text(text.replace("pitch_axis_sign: 1.0", "pitch_axis_sign: 0.5"))
    with pytest.raises(ScenarioError, match="ball_on_tray.pitch_axis_sign"):
        load_scenario(bad)
    bad.write_text(text + "\nunknown_key: 1\n")
    with pytest.raises(ScenarioError, match="unknown_key"):
        load_scenario(bad)
    bad.write_text(text.replace("position_weight: 5.0, ", ""))
    with pytest.raises(ScenarioError, match="reward"):
        BallBalancing(bad)
    with pytest.raises(ScenarioError, match="is run by its task|make_env"):
        from statrl_drake.drake.env import DrakeEnv

        DrakeEnv(systems_dir() / "ball_balancing.yaml")
    with pytest.raises(ValueError, match="targets"):
        BallBalancing().simulate_targets(np.zeros((3, 3)))


def test_gym_env_steps_like_the_diagram(env):
    pytest.importorskip("gymnasium")
    from statrl_drake.drake.gym import make_gym_env

    gym_env = make_gym_env("ball_balancing", max_episode_steps=5)
    obs, _ = gym_env.reset(seed=7)
    x0 = env.sample_initial_state(np.random.default_rng(7))
    targets = np.array([[0.02, -0.01]] * 5)
    states, _, _ = env.simulate_targets(targets, x0=x0)
    np.testing.assert_allclose(obs, states[0], atol=1e-12)
    for k in range(5):
        obs, reward, terminated, truncated, _ = gym_env.step(targets[k])
        np.testing.assert_allclose(obs, states[k + 1], atol=1e-9)
        expected = ball_reward(states[k + 1], targets[k], BOOK_REWARD).sum()
        assert reward == pytest.approx(expected)
    assert truncated and not terminated
    with pytest.raises(ValueError, match="action"):
        gym_env.step(np.array([np.nan, 0.0]))


def test_grid_centres_differ_from_the_printed_ones_at_two_kernels_only():
    from statrl_drake.drake.ball_balancing import BOOK_CENTERS, GRID_CENTERS

    differ = np.any(BOOK_CENTERS != GRID_CENTERS, axis=1)
    assert np.flatnonzero(differ).tolist() == [2, 6]
    grid = book_policy(centers="grid")
    printed = book_policy()
    np.testing.assert_array_equal(grid.params, printed.params)  # the same mu_1, sigma_1
    s = np.array([[-0.2, 0.4]])
    assert grid.policies[0].features(s)[0, 2] == pytest.approx(1.0)
    assert printed.policies[0].features(s)[0, 2] < 0.7
    with pytest.raises(ValueError, match="centers"):
        book_policy(centers="hex")


def test_a_ball_flung_off_the_tray_stays_finite(env):
    # A 4.7 rad swing of the wrist hits the ball off at several hundred rad/s of spin; in
    # free flight the discrete quaternion update would grow its norm to overflow within 4 s.
    targets = np.zeros((20, 2))
    targets[0] = [0.14, -0.05]
    targets[1, 0] = -4.73
    x0 = env.sample_initial_state(np.random.default_rng(2))
    states, _, info = env.simulate_targets(targets, x0=x0)
    assert 0 <= info.fell_at <= 2
    assert np.all(np.isfinite(info.plant_states)) and np.all(np.isfinite(states))
    b = env._built["ball"]
    q0 = b.floating_positions_start()
    norms = np.linalg.norm(info.plant_states[:, q0 : q0 + 4], axis=1)
    # Renormalised at every decision (without it the norm overflows here, to inf): it
    # grows within a period only.
    assert norms.max() < 1e20
    first = np.flatnonzero(np.isclose(info.times, 0.2 * (info.fell_at + 2)))[0]
    assert abs(norms[first] - 1.0) < 0.05
    # Off the tray the ball flies free: its height falls as in free fall.
    assert info.ball[-1, 2] < -0.5 * G * 2.0**2
