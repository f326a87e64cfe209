"""The rollout engine and PolicySystem: timing, determinism, parameters, failures, bad inputs."""

import math

import numpy as np
import pytest
from _helpers import OneParameterPolicy, check_rollouts_follow_the_seed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from statrl_drake.drake.env import DrakeEnv, RolloutError
from statrl_drake.drake.scenario import systems_dir
from statrl_drake.drake.systems import PolicySystem
from statrl_drake.drake.tasks import make_env
from statrl_drake.features.base import GaussianKernel, StateActionCopy
from statrl_drake.policies import (
    GaussianLinearPolicy,
    GibbsPolicy,
    UniformPolicy,
)
from statrl_drake.rollout import FunctionSampler


@pytest.fixture(scope="module")
def cartpole():
    return make_env("cartpole")


@pytest.fixture(scope="module")
def mountain_car():
    return make_env("mountain_car")


class IndexFromParams(OneParameterPolicy):
    """Takes action ``round(params[0])`` always: a policy whose behaviour is its parameter."""

    def __init__(self, n_actions: int, index: int = 0) -> None:
        super().__init__(index)
        self.n_actions = n_actions

    def probabilities(self, states):
        p = np.zeros((np.atleast_2d(states).shape[0], self.n_actions))
        p[:, int(round(self._p[0]))] = 1.0
        return p

    def sample(self, states, rng=None):
        return np.full(np.atleast_2d(states).shape[0], int(round(self._p[0])))


def book_gibbs(n_actions=3, seed=0, tau=1.0):
    centers = np.stack(
        np.meshgrid(np.linspace(0, 2 * np.pi, 4), np.linspace(-3 * np.pi, 3 * np.pi, 4)), -1
    ).reshape(-1, 2)
    features = StateActionCopy(GaussianKernel(centers, np.pi), n_actions)
    theta = np.random.default_rng(seed).normal(size=features.n_features)
    return GibbsPolicy(features, theta, tau=tau)


# ------------------------------------------------------------------- timing
def test_action_changes_only_at_multiples_of_the_control_period():
    """Log the PolicySystem's command at an unrelated fine period (12.3 ms) for 1 s.

    Between control instants ``k * 0.1`` and ``(k + 1) * 0.1`` every sample equals decision
    ``k``; at the instant itself the sample still shows decision ``k - 1`` (Drake publishes
    before it applies the discrete update at the same time).
    """
    builder = DiagramBuilder()
    policy_system = builder.AddSystem(
        PolicySystem(UniformPolicy(3), 2, 0.1, action_values=[[50.0], [-50.0], [0.0]])
    )
    source = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    builder.Connect(source.get_output_port(), policy_system.get_input_port())
    logger = builder.AddSystem(VectorLogSink(1, 0.0123))
    builder.Connect(policy_system.GetOutputPort("command"), logger.get_input_port())
    simulator = Simulator(builder.Build())
    policy_system.rng = np.random.default_rng(4)
    simulator.AdvanceTo(1.0)
    decisions = policy_system.record()[2][:, 0]
    np.testing.assert_array_equal(policy_system.decision_times(), np.arange(10) * 0.1)
    log = logger.FindLog(simulator.get_context())
    times, values = log.sample_times(), log.data()[0]
    assert len(set(decisions)) > 1
    for t, value in zip(times[1:], values[1:], strict=True):
        k = math.floor(t / 0.1 + 1e-12)
        assert value == decisions[k], f"command at t = {t} is {value}, expected decision {k}"


def test_engine_decides_at_k_times_period_from_time_zero(cartpole):
    _, info = cartpole.rollout_with_info(UniformPolicy(3), 3, 20, np.random.default_rng(0))
    np.testing.assert_allclose(
        info.decision_times, np.tile(np.arange(20) * 0.1, (3, 1)), atol=1e-12
    )
    np.testing.assert_allclose(info.times, np.arange(21) * 0.1)


# ------------------------------------------------------------- determinism
def test_same_seed_same_episodes_different_seeds_differ(cartpole):
    check_rollouts_follow_the_seed(cartpole, book_gibbs(), 3, 30, seed=7)


def test_each_episode_starts_from_its_own_initial_state(cartpole):
    """Episode k starts at t = 0 from the state its seed draws, whatever ran before."""
    seeds = np.array([11, 12, 13])
    episodes, info = cartpole.rollout_seeded(UniformPolicy(3), seeds, 15)
    for k, seed in enumerate(seeds):
        x0 = cartpole.sample_initial_plant_state(np.random.default_rng(seed))
        np.testing.assert_array_equal(info.states[k, 0], x0)
        np.testing.assert_array_equal(episodes.states[k, 0], cartpole.observe(x0))
        alone, _ = cartpole.rollout_seeded(UniformPolicy(3), seeds[k : k + 1], 15)
        np.testing.assert_array_equal(alone.states[0], episodes.states[k])
    assert len({tuple(s) for s in episodes.states[:, 0]}) == 3
    # The book's start distribution: uniform angle and velocity, cart at rest at 0.
    x_index = cartpole.plant_handle.position_index["cart_slider"]
    assert np.all(info.states[:, 0, x_index] == 0.0)


def test_observations_are_what_the_policy_saw(cartpole):
    episodes, info = cartpole.rollout_with_info(book_gibbs(), 2, 25, np.random.default_rng(3))
    np.testing.assert_array_equal(info.policy_observations, episodes.states[:, :-1])
    assert np.all((episodes.states[..., 0] >= 0) & (episodes.states[..., 0] < 2 * np.pi))
    np.testing.assert_allclose(episodes.rewards, np.cos(episodes.states[:, 1:, 0]))


def test_behaviour_log_probabilities(cartpole):
    uniform = cartpole.rollout(UniformPolicy(3), 2, 10, np.random.default_rng(0))
    np.testing.assert_allclose(uniform.logp_behavior, np.log(1 / 3))
    gibbs = book_gibbs()
    episodes = cartpole.rollout(gibbs, 2, 10, np.random.default_rng(0))
    s = episodes.states[:, :-1].reshape(-1, 2)
    a = episodes.actions[..., 0].reshape(-1)
    np.testing.assert_allclose(episodes.logp_behavior.reshape(-1), gibbs.log_prob(s, a))


# -------------------------------------------------------------- parameters
def test_param_sampler_sets_parameters_per_episode_without_rebuilding(mountain_car):
    policy = IndexFromParams(3, index=2)
    draws = iter([0.0, 1.0, 2.0, 1.0])
    episodes = mountain_car.rollout(
        policy,
        4,
        10,
        np.random.default_rng(0),
        param_sampler=FunctionSampler(lambda rng: [next(draws)]),
    )
    np.testing.assert_array_equal(episodes.policy_params[:, 0], [0, 1, 2, 1])
    np.testing.assert_array_equal(episodes.actions[..., 0], np.repeat([[0], [1], [2], [1]], 10, 1))
    assert policy.params[0] == 2.0  # the caller's policy is untouched
    assert len(mountain_car._built) == 1  # one diagram served all parameter vectors
    plain = mountain_car.rollout(policy, 2, 5, np.random.default_rng(0))
    assert plain.policy_params is None
    assert np.all(plain.actions == 2)


def test_policy_params_live_in_the_numeric_parameter(mountain_car):
    policy = IndexFromParams(3, index=0)
    mountain_car.rollout(policy, 1, 3, np.random.default_rng(0))
    built = mountain_car._built[1]
    built.policy_system.set_params(built.context, [1.0])
    np.testing.assert_array_equal(built.policy_system.get_params(built.context), [1.0])


def test_gaussian_policy_with_action_noise_on_a_box(tmp_path):
    """Box actions: actions as applied (noise included); logp of N(mean, sigma^2 + std^2)."""
    text = (systems_dir() / "cartpole.yaml").read_text()
    text = text.replace(
        "  kind: discrete\n  values: [[50.0], [-50.0], [0.0]]",
        "  kind: box\n  low: [-50.0]\n  high: [50.0]\n  noise_std: [3.0]",
    )
    path = tmp_path / "cartpole_box.yaml"
    path.write_text(text)
    env = DrakeEnv(path)
    assert not env.discrete
    kernel = GaussianKernel(np.array([[np.pi, 0.0]]), np.pi)
    policy = GaussianLinearPolicy(kernel, 1, mu=np.array([[10.0]]), sigma=4.0)
    episodes, info = env.rollout_with_info(policy, 2, 20, np.random.default_rng(0))
    mean = policy.mean(episodes.states[:, :-1].reshape(-1, 2))
    d = episodes.actions.reshape(-1, 1) - mean
    var = 4.0**2 + 3.0**2
    expected = -0.5 * d[:, 0] ** 2 / var - 0.5 * np.log(2 * np.pi * var)
    np.testing.assert_allclose(episodes.logp_behavior.reshape(-1), expected)
    np.testing.assert_allclose(info.commands, np.clip(episodes.actions, -50, 50))
    assert np.std(d) == pytest.approx(5.0, rel=0.3)


# ----------------------------------------------------------------- failures
@pytest.mark.parametrize("time_step", ["0.0", "0.001"])
def test_failed_simulation_names_episode_and_time_and_keeps_finished_episodes(tmp_path, time_step):
    """A force of 1e300 N in episode 2: the continuous plant's integrator fails, the
    discrete plant's state turns non-finite; either way the error names episode and time."""
    text = (systems_dir() / "cartpole.yaml").read_text()
    text = text.replace(
        "values: [[50.0], [-50.0], [0.0]]", "values: [[50.0], [-50.0], [0.0], [1.0e300]]"
    )
    text = text.replace("  time_step: 0.0\n", f"  time_step: {time_step}\n")
    path = tmp_path / "cartpole_explodes.yaml"
    path.write_text(text)
    env = DrakeEnv(path)
    draws = iter([0.0, 1.0, 3.0])
    with pytest.raises(RolloutError) as info:
        env.rollout(
            IndexFromParams(4),
            3,
            20,
            np.random.default_rng(0),
            param_sampler=FunctionSampler(lambda rng: [next(draws)]),
        )
    err = info.value
    assert err.episode == 2
    assert "episode 2" in str(err) and "t = " in str(err)
    assert 0.0 <= err.time <= 2.0
    assert err.episodes is not None and err.episodes.n_episodes == 2
    np.testing.assert_array_equal(err.episodes.policy_params[:, 0], [0, 1])


# --------------------------------------------------------------- bad inputs
class OutOfRange(IndexFromParams):
    def sample(self, states, rng=None):
        return np.full(np.atleast_2d(states).shape[0], 5)


def test_action_outside_the_action_set_is_a_clear_error(cartpole):
    with pytest.raises(ValueError, match=r"action 5 .* outside the action set \{0, \.\.\., 2\}"):
        cartpole.rollout(OutOfRange(3), 1, 5, np.random.default_rng(0))


def test_policy_of_the_wrong_dimension_is_a_clear_error(cartpole):
    four_d = StateActionCopy(GaussianKernel(np.zeros((5, 4)), 1.0), 3)
    with pytest.raises(ValueError, match="dimension 2"):
        cartpole.rollout(GibbsPolicy(four_d), 1, 5, np.random.default_rng(0))
    with pytest.raises(ValueError, match="n_actions=4"):
        cartpole.rollout(UniformPolicy(4), 1, 5, np.random.default_rng(0))
    kernel = GaussianKernel(np.zeros((3, 2)), 1.0)
    with pytest.raises(ValueError, match="discrete"):
        cartpole.rollout(GaussianLinearPolicy(kernel), 1, 5, np.random.default_rng(0))
    with pytest.raises(TypeError, match="Generator"):
        cartpole.rollout(UniformPolicy(3), 1, 5, 0)
    with pytest.raises(ValueError, match="n_episodes"):
        cartpole.rollout(UniformPolicy(3), 0, 5, np.random.default_rng(0))


# ---------------------------------------------------------------- speed
# ------------------------------------------------------------ observer/pool
def test_fast_observer_path_equals_the_vectorised_map():
    from statrl_drake.drake.systems import Observer

    observer = Observer(
        np.array([0, 1, 2, 3]),
        np.array([1.0, 180 / np.pi, 1.0, 1.0]),
        ("zero_to_two_pi", "minus_pi_to_pi", "none", "minus_pi_to_pi"),
    )
    states = np.random.default_rng(0).uniform(-20, 20, (200, 5))
    states[0, :4] = [-1e-18, np.pi, 0.0, -np.pi]  # the rounding edges of the wraps
    batch = observer(states)
    for x, expected in zip(states, batch, strict=True):
        np.testing.assert_allclose(observer.one(x), expected, rtol=1e-15, atol=1e-12)
    assert np.all((batch[:, 0] >= 0) & (batch[:, 0] < 2 * np.pi))
    assert np.all((batch[:, 3] >= -np.pi) & (batch[:, 3] < np.pi))


def test_process_pool_gives_the_serial_episodes(mountain_car):
    from statrl_drake.drake.pool import RolloutPool

    serial = mountain_car.rollout(UniformPolicy(3), 5, 30, np.random.default_rng(9))
    with RolloutPool("mountain_car", n_workers=2) as pool:
        pooled = pool.rollout(UniformPolicy(3), 5, 30, np.random.default_rng(9))
    np.testing.assert_array_equal(serial.states, pooled.states)
    np.testing.assert_array_equal(serial.actions, pooled.actions)
