"""The 1-D toy task of §9.2.4.1: dynamics, closed-form returns against Monte Carlo, seeds."""

import numpy as np
import pytest

from statrl_drake.envs.toy import LinearStateFeatures, LinearToyTask
from statrl_drake.policies import DeterministicLinearPolicy, GaussianLinearPolicy, GaussianPrior
from statrl_drake.rollout import FunctionSampler

ENV = LinearToyTask()
FEATURES = LinearStateFeatures()


def gaussian(mu=-0.8, sigma=1.0):
    return GaussianLinearPolicy(FEATURES, 1, [[mu]], sigma)


def deterministic(theta=0.0):
    return DeterministicLinearPolicy(FEATURES, 1, [[theta]])


def assert_within_se(samples, expected, k=4.0):
    """The sample mean lies within ``k`` standard errors of ``expected``."""
    se = samples.std() / np.sqrt(samples.size)
    assert abs(samples.mean() - expected) < k * se, (samples.mean(), expected, se)


def test_rollout_shapes_dynamics_and_reward():
    ep = ENV.rollout(gaussian(), 4000, 6, np.random.default_rng(0))
    assert ep.states.shape == (4000, 7, 1) and ep.actions.shape == (4000, 6, 1)
    s, a = ep.states[:, :-1, 0], ep.actions[:, :, 0]
    noise = ep.states[:, 1:, 0] - s - a
    assert abs(noise.std() - 0.5) < 0.01 and abs(noise.mean()) < 0.01
    assert abs(ep.states[:, 0, 0].std() - 1.0) < 0.05
    np.testing.assert_allclose(ep.rewards, np.exp(-0.5 * (s * s + a * a)) + 1.0)
    assert np.all((ep.rewards > 1.0) & (ep.rewards <= 2.0))


def test_logp_behavior_is_the_gaussian_policys_density():
    policy = gaussian(-0.3, 0.7)
    ep = ENV.rollout(policy, 5, 4, np.random.default_rng(1))
    expected = policy.log_prob(ep.states[:, :-1].reshape(-1, 1), ep.actions.reshape(-1, 1))
    np.testing.assert_allclose(ep.logp_behavior, expected.reshape(5, 4))
    assert ENV.rollout(deterministic(), 5, 4, np.random.default_rng(1)).logp_behavior is None


@pytest.mark.parametrize("theta", [-1.2, -0.6, 0.0])
def test_linear_return_closed_form_matches_monte_carlo(theta):
    ep = ENV.rollout(deterministic(theta), 40000, 10, np.random.default_rng(2))
    assert_within_se(ep.returns(0.9), ENV.expected_return_linear(theta, 10))


@pytest.mark.parametrize(("mu", "sigma"), [(-0.8, 1.0), (-0.2, 0.3)])
def test_gaussian_return_closed_form_matches_monte_carlo(mu, sigma):
    ep = ENV.rollout(gaussian(mu, sigma), 40000, 10, np.random.default_rng(3))
    assert_within_se(ep.returns(0.9), ENV.expected_return_gaussian(mu, sigma, 10))


def test_prior_return_closed_form_matches_monte_carlo():
    prior = GaussianPrior([-0.8], 1.0)
    ep = ENV.rollout(deterministic(), 40000, 20, np.random.default_rng(4), param_sampler=prior)
    assert_within_se(ep.returns(0.9), ENV.expected_return_prior(-0.8, 1.0, 20))


def test_prior_gradient_is_the_derivative_of_the_prior_return():
    h = 1e-5
    for eta, tau, horizon in [(-0.8, 1.0, 10), (-1.5, 0.4, 50)]:
        numeric = [
            (
                ENV.expected_return_prior(eta + h, tau, horizon)
                - ENV.expected_return_prior(eta - h, tau, horizon)
            )
            / (2 * h),
            (
                ENV.expected_return_prior(eta, tau + h, horizon)
                - ENV.expected_return_prior(eta, tau - h, horizon)
            )
            / (2 * h),
        ]
        np.testing.assert_allclose(ENV.prior_gradient(eta, tau, horizon), numeric, atol=1e-6)


def test_a_tiny_prior_is_the_deterministic_policy():
    np.testing.assert_allclose(
        ENV.expected_return_prior(-0.6, 1e-6, 10), ENV.expected_return_linear(-0.6, 10)
    )
    np.testing.assert_allclose(
        ENV.expected_return_gaussian(-0.6, 0.0, 10), ENV.expected_return_linear(-0.6, 10)
    )


def test_optimal_gain_is_a_maximum():
    theta, best = ENV.optimal_linear_gain(10)
    assert -0.7 < theta < -0.55
    grid = np.linspace(-2.5, 1.0, 701)
    assert best >= ENV.expected_return_linear(grid, 10).max() - 1e-9


def test_per_episode_parameters_one_draw_function_or_the_prior():
    prior = GaussianPrior([-0.5], 0.3)
    batched = ENV.rollout(deterministic(), 6, 3, np.random.default_rng(5), param_sampler=prior)
    one_at_a_time = FunctionSampler(lambda rng: prior.sample(1, rng)[0])
    per_episode = ENV.rollout(
        deterministic(), 6, 3, np.random.default_rng(5), param_sampler=one_at_a_time
    )
    assert batched.policy_params.shape == (6, 1) and batched.logp_behavior is None
    np.testing.assert_array_equal(batched.policy_params, per_episode.policy_params)
    np.testing.assert_array_equal(batched.states, per_episode.states)
    # Each episode ran its own theta: a_t = theta_n s_t.
    np.testing.assert_allclose(
        batched.actions[:, :, 0], batched.policy_params * batched.states[:, :-1, 0]
    )


def test_same_seed_same_rollout():
    a = ENV.rollout(gaussian(), 7, 5, np.random.default_rng(11))
    b = ENV.rollout(gaussian(), 7, 5, np.random.default_rng(11))
    c = ENV.rollout(gaussian(), 7, 5, np.random.default_rng(12))
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.actions, b.actions)
    assert not np.array_equal(a.states, c.states)


def test_initial_states_are_used():
    ep = ENV.rollout(
        deterministic(-1.0), 3, 2, np.random.default_rng(0), initial_states=[1.0, 2.0, 3.0]
    )
    np.testing.assert_array_equal(ep.states[:, 0, 0], [1.0, 2.0, 3.0])


def test_bad_inputs_raise_clear_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n_episodes"):
        ENV.rollout(gaussian(), 0, 5, rng)
    with pytest.raises(ValueError, match="horizon"):
        ENV.rollout(gaussian(), 2, 1.5, rng)
    with pytest.raises(TypeError, match="Generator"):
        ENV.rollout(gaussian(), 2, 5, 0)
    with pytest.raises(ValueError, match="initial_states"):
        ENV.rollout(gaussian(), 2, 5, rng, initial_states=[0.0, 1.0, 2.0])
    with pytest.raises(TypeError, match="sample_with_params"):
        ENV.rollout(gaussian(), 2, 5, rng, param_sampler=GaussianPrior([0.0]))

    class WrongCount:
        def sample(self, n, rng):
            return np.zeros((n + 1, 1))

    with pytest.raises(ValueError, match=r"expected \(2, B\)"):
        ENV.rollout(deterministic(), 2, 5, rng, param_sampler=WrongCount())
    with pytest.raises(ValueError, match="params has shape"):
        ENV.rollout(
            deterministic(), 2, 5, rng, param_sampler=FunctionSampler(lambda r: np.zeros(3))
        )
    with pytest.raises(TypeError, match=r"sample\(n, rng\).*FunctionSampler"):
        ENV.rollout(deterministic(), 2, 5, rng, param_sampler=lambda r: np.zeros(1))
    with pytest.raises(ValueError, match="noise_std"):
        LinearToyTask(noise_std=-1.0)
    with pytest.raises(ValueError, match="state_dim"):
        LinearStateFeatures(0)
