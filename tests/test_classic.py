"""The book's pendulum (§4.5.1) and mountain car (§4.5.2): equations, physics, rollouts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _helpers import check_rollouts_follow_the_seed

from statrl_drake.envs.classic import (
    BookMountainCar,
    BookPendulum,
    MountainCarParams,
    PendulumParams,
    mountain_car_reward,
    mountain_car_step,
    pendulum_reward,
    pendulum_step,
)
from statrl_drake.policies import (
    DeterministicLinearPolicy,
    EpsilonGreedyPolicy,
    GaussianLinearPolicy,
    GibbsPolicy,
    GreedyPolicy,
    UniformPolicy,
)


# --------------------------------------------------- scalar reference versions
def pendulum_scalar(phi: float, phidot: float, a: float) -> tuple[float, float]:
    """The book's equation written out with the default constants, no numpy."""
    big_w, w, d, length, dt = 8.0, 2.0, 0.5, 0.5, 0.1
    alpha = 1.0 / (big_w + w)
    acc = (
        9.8 * math.sin(phi)
        - alpha * w * d * phidot * phidot * math.sin(2.0 * phi) / 2.0
        + alpha * math.cos(phi) * a
    ) / (4.0 * length / 3.0 - alpha * w * d * math.cos(phi) ** 2)
    phidot_next = phidot + acc * dt
    return (phi + phidot_next * dt) % (2.0 * math.pi), phidot_next


def mountain_car_scalar(x: float, v: float, a: float) -> tuple[float, float]:
    w, k, dt = 0.2, 0.3, 0.1
    v_next = v + (-9.8 * w * math.cos(3.0 * x) + a / w - k * v) * dt
    v_next = min(max(v_next, -1.5), 1.5)
    x_next = x + v_next * dt
    if x_next <= -1.2:
        x_next, v_next = -1.2, max(v_next, 0.0)
    return min(x_next, 0.5), v_next


class BangBang:
    """Push in the direction of the velocity (index 0 = +0.2, index 1 = -0.2)."""

    discrete = True
    n_actions = 3

    def sample(self, states, rng):
        return np.where(states[:, 1] >= 0.0, 0, 1).astype(np.int64)


# ------------------------------------------------------------------ equations
def test_pendulum_single_step_matches_hand_computation():
    phi, phidot, a = 0.7, -1.3, 50.0
    expected = pendulum_scalar(phi, phidot, a)
    got = pendulum_step(np.array([[phi, phidot]]), np.array([a]))
    np.testing.assert_allclose(got[0], expected, rtol=1e-13)
    # Worked by hand: numerator 6.31334 - 0.08327 + 3.82421 = 10.05428, denominator
    # 2/3 - 0.1 * 0.58498 = 0.60817, so the angular acceleration is 16.532.
    assert got[0, 1] == pytest.approx(-1.3 + 0.1 * 16.532, abs=1e-4)


def test_mountain_car_single_step_matches_hand_computation():
    x, v, a = -0.3, 0.4, -0.2
    got = mountain_car_step(np.array([[x, v]]), np.array([a]))
    np.testing.assert_allclose(got[0], mountain_car_scalar(x, v, a), rtol=1e-13)
    # -1.96 cos(-0.9) - 1 - 0.12 = -2.33843...
    assert got[0, 1] == pytest.approx(0.4 + 0.1 * (-1.96 * math.cos(-0.9) - 1.0 - 0.12))


@pytest.mark.parametrize(
    ("step", "scalar", "forces", "low", "high"),
    [
        (pendulum_step, pendulum_scalar, (50.0, -50.0, 0.0), (-7.0, -12.0), (7.0, 12.0)),
        (mountain_car_step, mountain_car_scalar, (0.2, -0.2, 0.0), (-1.2, -1.5), (0.5, 1.5)),
    ],
)
def test_vectorised_step_equals_per_sample(step, scalar, forces, low, high):
    rng = np.random.default_rng(3)
    states = rng.uniform(low, high, size=(200, 2))
    f = rng.choice(forces, size=200)
    batch = step(states, f)
    for m in range(200):
        np.testing.assert_allclose(batch[m], scalar(*states[m], f[m]), rtol=1e-12, atol=1e-14)
        np.testing.assert_array_equal(batch[m], step(states[m : m + 1], f[m : m + 1])[0])


def test_step_does_not_mutate_inputs():
    states = np.array([[6.2, 3.0], [-0.1, -2.0]])
    forces = np.array([50.0, -50.0])
    before = states.copy(), forces.copy()
    pendulum_step(states, forces)
    mountain_car_step(states * 0.1, forces * 0.0)
    np.testing.assert_array_equal(states, before[0])
    np.testing.assert_array_equal(forces, before[1])


def test_pendulum_angle_wrapped_velocity_not_clipped():
    rng = np.random.default_rng(0)
    states = rng.uniform((-20.0, -15.0), (20.0, 15.0), size=(500, 2))
    nxt = pendulum_step(states, rng.choice([50.0, -50.0, 0.0], size=500))
    assert np.all((nxt[:, 0] >= 0.0) & (nxt[:, 0] < 2.0 * math.pi))
    assert np.abs(nxt[:, 1]).max() > math.pi
    # Shifting the angle by 2 pi changes nothing.
    shifted = pendulum_step(states + [2.0 * math.pi, 0.0], np.zeros(500))
    np.testing.assert_allclose(shifted, pendulum_step(states, np.zeros(500)), atol=1e-9)
    # A step that lands just below 0 comes out just below 2 pi, never at 2 pi itself.
    edge = pendulum_step(np.array([[1e-18, -1e-16], [0.0, 0.0]]), np.zeros(2))
    assert np.all(edge[:, 0] < 2.0 * math.pi)


# -------------------------------------------------------------------- physics
def test_pendulum_falls_away_from_upright():
    params = PendulumParams()
    for phi0, sign in ((0.05, 1.0), (2.0 * math.pi - 0.05, -1.0)):
        s = np.array([[phi0, 0.0]])
        cos_phi = [math.cos(phi0)]
        for _ in range(12):
            s = pendulum_step(s, np.zeros(1), params)
            assert sign * s[0, 1] > 0.0  # angular velocity points away from phi = 0
            cos_phi.append(math.cos(s[0, 0]))
        assert np.all(np.diff(cos_phi) < 0.0)
        assert cos_phi[-1] < -0.99  # at the bottom after 1.2 s


def test_pendulum_hanging_is_stable():
    # Without force the pole swings about phi = pi and does not get over the top.
    s = np.array([[math.pi + 0.5, 0.0]])
    for _ in range(500):
        s = pendulum_step(s, np.zeros(1))
        assert abs(s[0, 0] - math.pi) < 0.6
    # At rest exactly hanging, it stays.
    rest = pendulum_step(np.array([[math.pi, 0.0]]), np.zeros(1))
    np.testing.assert_allclose(rest, [[math.pi, 0.0]], atol=1e-14)


def test_mountain_car_engine_too_weak_but_rocking_reaches_goal():
    bottom = np.array([[-math.pi / 6.0, 0.0]])
    # At rest in the valley with no force, the car stays (the book's equilibrium).
    np.testing.assert_allclose(mountain_car_step(bottom, np.zeros(1)), bottom, atol=1e-14)
    s = bottom.copy()
    for _ in range(1000):
        s = mountain_car_step(s, np.full(1, 0.2))
        assert s[0, 0] < 0.0  # never gets near the right hilltop
    env = BookMountainCar()
    ep = env.rollout(BangBang(), 1, 300, np.random.default_rng(0), initial_states=bottom)
    reached = np.flatnonzero(ep.states[0, 1:, 0] >= 0.5)
    assert reached.size and reached[0] < 300
    assert np.all(ep.rewards[0, reached[0] :] == 1.0)  # stays at the goal, pushing on


def test_mountain_car_box():
    s = np.array([[-1.19, -1.0], [0.49, 1.0], [0.0, 5.0], [-1.2, 0.0]])
    nxt = mountain_car_step(s, np.array([-0.2, 0.2, 0.0, -0.2]))
    assert nxt[0, 0] == -1.2 and nxt[0, 1] == 0.0  # hits the left wall and stops
    assert nxt[1, 0] == 0.5 and nxt[1, 1] > 0.0  # held at the goal, velocity kept
    assert nxt[2, 1] == 1.5  # velocity clipped
    assert nxt[3, 0] > -1.2 and nxt[3, 1] > 0.0  # the slope at the wall beats the engine


# -------------------------------------------------------------------- rewards
def test_rewards():
    s = np.array([[0.0, 1.0], [math.pi, 0.0], [math.pi / 2.0, 0.0]])
    np.testing.assert_allclose(pendulum_reward(s), [1.0, -1.0, 0.0], atol=1e-15)
    s = np.array([[0.5, 0.0], [0.4999, 1.0], [-1.2, 0.0]])
    np.testing.assert_array_equal(mountain_car_reward(s), [1.0, -0.01, -0.01])
    custom = MountainCarParams(goal=0.4)
    np.testing.assert_array_equal(mountain_car_reward(s, custom), [1.0, 1.0, -0.01])


# -------------------------------------------------------------------- rollouts
@pytest.mark.parametrize("env", [BookPendulum(), BookMountainCar()], ids=repr)
def test_rollout_is_consistent_with_step_and_reward(env):
    ep = env.rollout(UniformPolicy(3), 7, 20, np.random.default_rng(1))
    assert (ep.n_episodes, ep.horizon, ep.state_dim, ep.n_actions) == (7, 20, 2, 3)
    forces = np.asarray(env.params.forces)[ep.actions[:, :, 0]]
    for t in range(20):
        np.testing.assert_array_equal(
            ep.states[:, t + 1], env.dynamics(ep.states[:, t], forces[:, t])
        )
    np.testing.assert_array_equal(
        ep.rewards, env.reward(None, None, ep.states[:, 1:].reshape(-1, 2)).reshape(7, 20)
    )
    np.testing.assert_allclose(ep.logp_behavior, math.log(1.0 / 3.0))
    assert env.gamma == 0.95 and env.n_actions == 3 and env.state_dim == 2


@pytest.mark.parametrize("make", [BookPendulum, BookMountainCar])
def test_rollout_determinism(make):
    env = make()
    theta = np.random.default_rng(9).normal(size=env.book_features().n_features)
    policy = GibbsPolicy(env.book_features(), theta, tau=2.0)
    check_rollouts_follow_the_seed(env, policy, 10, 30, seed=5, actions_differ=True)


def test_logp_behavior_per_policy_kind():
    env = BookPendulum()
    feats = env.book_features()
    theta = np.random.default_rng(2).normal(size=feats.n_features)
    rng = np.random.default_rng(0)
    gibbs = GibbsPolicy(feats, theta)
    ep = env.rollout(gibbs, 4, 6, rng)
    s, a = ep.states[:, :-1].reshape(-1, 2), ep.actions[:, :, 0].reshape(-1)
    np.testing.assert_allclose(ep.logp_behavior.reshape(-1), gibbs.log_prob(s, a))
    assert np.all(env.rollout(GreedyPolicy(feats, theta), 4, 6, rng).logp_behavior == 0.0)
    eps = env.rollout(EpsilonGreedyPolicy(feats, theta, 0.3), 4, 6, rng).logp_behavior
    assert np.all(np.isfinite(eps)) and np.all(eps < 0.0)


def test_continuous_mode():
    env = BookPendulum(continuous=True)
    policy = GaussianLinearPolicy(env.book_state_features(), 1, sigma=20.0)
    ep = env.rollout(policy, 5, 8, np.random.default_rng(0))
    assert ep.n_actions is None and ep.actions.shape == (5, 8, 1)
    np.testing.assert_array_equal(
        ep.states[:, 1], pendulum_step(ep.states[:, 0], ep.actions[:, 0, 0])
    )
    np.testing.assert_allclose(
        ep.logp_behavior[:, 0], policy.log_prob(ep.states[:, 0], ep.actions[:, 0])
    )
    car = BookMountainCar(continuous=True)
    det = DeterministicLinearPolicy(car.book_state_features(), 1, np.full(12, 0.05))
    ep = car.rollout(det, 3, 4, np.random.default_rng(0))
    assert ep.logp_behavior is None
    np.testing.assert_allclose(ep.actions[:, 0], det.sample(ep.states[:, 0]))


# ------------------------------------------------------- start states, features
def test_initial_states():
    rng = np.random.default_rng(0)
    s = BookPendulum().sample_initial_states(4000, rng)
    assert np.all((s[:, 0] >= 0) & (s[:, 0] < 2 * math.pi) & (np.abs(s[:, 1]) <= math.pi))
    assert s[:, 0].mean() == pytest.approx(math.pi, abs=0.1)
    s = BookMountainCar().sample_initial_states(4000, rng)
    assert np.all((s[:, 0] >= -1.2) & (s[:, 0] <= 0.5) & (np.abs(s[:, 1]) <= 1.5))
    assert s[:, 0].mean() == pytest.approx(-0.35, abs=0.05)
    fixed = BookPendulum(initial=[math.pi, 0.0]).sample_initial_states(3, rng)
    np.testing.assert_array_equal(fixed, [[math.pi, 0.0]] * 3)
    sampler = BookMountainCar(
        initial=lambda n, g: np.column_stack([g.uniform(-0.6, -0.4, n), np.zeros(n)])
    )
    s = sampler.rollout(UniformPolicy(3), 6, 2, rng).states[:, 0]
    assert np.all((s[:, 0] >= -0.6) & (s[:, 0] <= -0.4) & (s[:, 1] == 0.0))


def test_book_features():
    pend, car = BookPendulum(), BookMountainCar()
    c = pend.book_kernel_centers()
    assert c.shape == (16, 2)
    np.testing.assert_allclose(c[0], [0.0, -3 * math.pi])
    np.testing.assert_allclose(c[1], [0.0, -math.pi])
    np.testing.assert_allclose(c[-1], [2 * math.pi, 3 * math.pi])
    assert car.book_kernel_centers().shape == (12, 2)
    np.testing.assert_allclose(car.book_kernel_centers()[4], [0.35, -1.5])
    fp, fc = pend.book_features(), car.book_features()
    assert (fp.n_features, fc.n_features) == (48, 36)
    assert (fp.state_features.sigma, fc.state_features.sigma) == (math.pi, 1.0)
    phi = fp(np.array([[0.0, -3 * math.pi]]), np.array([2]))
    assert phi.shape == (1, 48) and phi[0, 2] == 1.0 and np.count_nonzero(phi) == 16


# ----------------------------------------------------------------- bad inputs
def test_bad_inputs():
    ok = np.zeros((3, 2))
    for step in (pendulum_step, mountain_car_step):
        with pytest.raises(ValueError, match=r"forces has shape \(2,\), expected \(3,\)"):
            step(ok, np.zeros(2))
        with pytest.raises(ValueError, match="forces has shape"):
            step(ok, np.zeros((3, 2)))
        with pytest.raises(ValueError, match=r"states has shape \(3,\)"):
            step(np.zeros(3), np.zeros(3))
        with pytest.raises(ValueError, match="states contains NaN"):
            step(np.array([[0.0, 0.0], [np.nan, 0.0], [0.0, 0.0]]), np.zeros(3))
        with pytest.raises(ValueError, match="forces contains NaN"):
            step(ok, np.array([0.0, np.inf, 0.0]))
    with pytest.raises(ValueError, match="next_states"):
        pendulum_reward(np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="cart_mass"):
        PendulumParams(cart_mass=-1.0)
    with pytest.raises(ValueError, match="x_min < x_max"):
        MountainCarParams(x_min=1.0)


def test_bad_rollout_arguments():
    env, rng = BookPendulum(), np.random.default_rng(0)
    with pytest.raises(ValueError, match="needs a discrete policy"):
        env.rollout(GaussianLinearPolicy(env.book_state_features()), 2, 2, rng)
    with pytest.raises(ValueError, match="needs a continuous policy"):
        BookPendulum(continuous=True).rollout(UniformPolicy(3), 2, 2, rng)
    with pytest.raises(ValueError, match="n_actions=4"):
        env.rollout(UniformPolicy(4), 2, 2, rng)
    with pytest.raises(ValueError, match="n_episodes"):
        env.rollout(UniformPolicy(3), 0, 2, rng)
    with pytest.raises(ValueError, match="horizon"):
        env.rollout(UniformPolicy(3), 2, 1.5, rng)
    with pytest.raises(TypeError, match="Generator"):
        env.rollout(UniformPolicy(3), 2, 2, 0)
    with pytest.raises(ValueError, match=r"initial_states has shape \(3, 2\)"):
        env.rollout(UniformPolicy(3), 2, 2, rng, initial_states=np.zeros((3, 2)))

    class OutOfRange(BangBang):
        def sample(self, states, rng):
            return np.full(states.shape[0], 3)

    with pytest.raises(ValueError, match="action index out of range"):
        env.rollout(OutOfRange(), 2, 2, rng)
