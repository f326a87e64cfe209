"""Policies: distributions, sampling frequencies and gradients against finite differences."""

import numpy as np
import pytest

from statrl_drake.features import GaussianKernel, StateActionCopy
from statrl_drake.policies import (
    DeterministicLinearPolicy,
    EpsilonGreedyPolicy,
    GaussianLinearPolicy,
    GibbsPolicy,
    GreedyPolicy,
    ParameterFree,
    TabularPolicy,
    UniformPolicy,
)

RNG = np.random.default_rng(0)
FEATURES = StateActionCopy(GaussianKernel(np.linspace(0, 10, 4), 2.0), 3)


def finite_difference(policy, states, actions, eps=1e-6):
    theta = policy.params
    grads = []
    for i in range(theta.size):
        step = np.zeros_like(theta)
        step[i] = eps
        policy.params = theta + step
        up = policy.log_prob(states, actions)
        policy.params = theta - step
        down = policy.log_prob(states, actions)
        grads.append((up - down) / (2 * eps))
    policy.params = theta
    return np.array(grads).T


def test_gibbs_gradient_matches_finite_differences():
    policy = GibbsPolicy(FEATURES, RNG.normal(size=12), tau=0.7)
    states = RNG.uniform(0, 10, size=(6, 1))
    actions = policy.sample(states, RNG)
    np.testing.assert_allclose(
        policy.grad_log_prob(states, actions),
        finite_difference(policy, states, actions),
        atol=1e-7,
    )


@pytest.mark.parametrize("action_dim", [1, 2])
def test_gaussian_gradient_matches_finite_differences(action_dim):
    features = GaussianKernel(RNG.normal(size=(3, 2)), 1.0)
    policy = GaussianLinearPolicy(features, action_dim, RNG.normal(size=(3, action_dim)), 0.6)
    states = RNG.normal(size=(5, 2))
    actions = policy.sample(states, RNG)
    np.testing.assert_allclose(
        policy.grad_log_prob(states, actions),
        finite_difference(policy, states, actions),
        atol=1e-6,
    )


def test_gaussian_log_prob_is_the_normal_density():
    features = GaussianKernel(np.zeros((1, 1)), 1.0)
    policy = GaussianLinearPolicy(features, 1, np.array([[2.0]]), sigma=0.5)
    s = np.zeros((1, 1))
    a = np.array([[1.3]])
    expected = -((1.3 - 2.0) ** 2) / (2 * 0.25) - np.log(0.5 * np.sqrt(2 * np.pi))
    assert policy.log_prob(s, a)[0] == pytest.approx(expected)


def test_epsilon_greedy_probabilities_and_sampling():
    policy = EpsilonGreedyPolicy(FEATURES, RNG.normal(size=12), epsilon=0.3)
    states = np.full((20000, 1), 4.0)
    greedy = GreedyPolicy(FEATURES, policy.params).sample(states[:1])[0]
    probs = policy.probabilities(states[:1])[0]
    assert probs[greedy] == pytest.approx(1 - 0.3 + 0.1)
    assert probs.sum() == pytest.approx(1.0)
    freq = np.bincount(policy.sample(states, np.random.default_rng(1)), minlength=3) / 20000
    # 4 standard errors of a frequency estimate with 20000 draws
    assert np.all(np.abs(freq - probs) < 4 * np.sqrt(probs * (1 - probs) / 20000))


def test_gibbs_limits_and_log_prob():
    theta = RNG.normal(size=12)
    states = RNG.uniform(0, 10, size=(5, 1))
    cold = GibbsPolicy(FEATURES, theta, tau=1e-4)
    greedy = GreedyPolicy(FEATURES, theta)
    np.testing.assert_array_equal(cold.probabilities(states).argmax(1), greedy.sample(states))
    hot = GibbsPolicy(FEATURES, theta, tau=1e6)
    np.testing.assert_allclose(hot.probabilities(states), 1 / 3, atol=1e-5)
    a = hot.sample(states, RNG)
    np.testing.assert_allclose(
        hot.log_prob(states, a), np.log(hot.probabilities(states)[np.arange(5), a])
    )


def test_tabular_uniform_and_deterministic():
    table = TabularPolicy.deterministic([0, 1, 1], n_actions=2)
    np.testing.assert_array_equal(table.sample(np.array([[1.0], [2.0], [3.0]]), RNG), [0, 1, 1])
    assert np.all(table.log_prob(np.array([[1.0]]), np.array([1])) == -np.inf)
    uniform = UniformPolicy(4)
    np.testing.assert_allclose(uniform.probabilities(np.zeros((2, 3))), 0.25)
    det = DeterministicLinearPolicy(GaussianKernel(np.zeros((2, 1)), 1.0), 1, np.array([1.0, 2.0]))
    np.testing.assert_allclose(det.sample(np.zeros((1, 1))), [[3.0]])


def test_bad_inputs():
    with pytest.raises(ValueError, match="theta has 5 entries"):
        GibbsPolicy(FEATURES, np.zeros(5))
    with pytest.raises(ValueError, match="epsilon"):
        EpsilonGreedyPolicy(FEATURES, epsilon=0.0)
    with pytest.raises(ValueError, match="sigma"):
        GaussianLinearPolicy(GaussianKernel([0.0], 1.0), sigma=-1.0)
    with pytest.raises(ValueError, match="out of range"):
        GibbsPolicy(FEATURES).log_prob(np.zeros((2, 1)), np.array([0, 3]))
    with pytest.raises(TypeError, match="Generator"):
        GibbsPolicy(FEATURES).sample(np.zeros((2, 1)), 42)
    with pytest.raises(ValueError, match="NaN"):
        GibbsPolicy(FEATURES).params = np.full(12, np.nan)
    with pytest.raises(ValueError, match="distribution"):
        TabularPolicy(np.array([[0.5, 0.6]]))


def test_one_state_sampling_draws_what_the_batched_rule_draws():
    # The one-state path (a Drake decision) takes the same uniform and the same index as
    # the inverse CDF over a batch, including probabilities that round at the top.
    rng = np.random.default_rng(3)
    policy = GibbsPolicy(StateActionCopy(GaussianKernel(rng.normal(size=(4, 2)), 1.0), 5))
    policy.params = 3.0 * rng.normal(size=policy.n_params)
    states = rng.normal(size=(300, 2))
    one = np.random.default_rng(9)
    singles = [int(policy.sample(s[None, :], one)[0]) for s in states]
    batched = np.random.default_rng(9)
    probs = policy.probabilities(states)
    u = np.array([batched.random(1)[0] for _ in states])
    expected = np.minimum((u[:, None] >= np.cumsum(probs, axis=1)).sum(axis=1), 4)
    np.testing.assert_array_equal(singles, expected)
    assert one.random() == batched.random()  # the streams are in the same place
    assert len(set(singles)) > 1


def test_parameter_free_policies_take_only_an_empty_parameter_vector():
    from statrl_drake.drake.humanoid import RandomTargetPolicy
    from statrl_drake.model_based import UniformBoxPolicy
    from statrl_drake.planning.mpc import RecedingHorizonPolicy

    for cls in (UniformPolicy, UniformBoxPolicy, RandomTargetPolicy, RecedingHorizonPolicy):
        assert issubclass(cls, ParameterFree) and cls.n_params == 0
    policy = UniformBoxPolicy([-1.0, 0.0], [1.0, 2.0])
    policy.params = np.zeros(0)
    assert policy.params.shape == (0,)
    with pytest.raises(ValueError, match="UniformBoxPolicy has no parameters, got 2 values"):
        policy.params = [0.0, 1.0]
