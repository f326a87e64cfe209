"""RWR and its sample-reuse variants (book ch. 8) against the book's formulas written out."""

from __future__ import annotations

import numpy as np
import pytest

from statrl_drake import importance
from statrl_drake.data import Episodes
from statrl_drake.features import GaussianKernel
from statrl_drake.policies import GaussianLinearPolicy
from statrl_drake.search.rwr import (
    IndependentPolicies,
    aiw_coefficients,
    choose_nu,
    iwcv_score,
    rwr,
    rwr_update,
)

GAMMA = 0.9


def _policy(mu=None, sigma=0.5) -> GaussianLinearPolicy:
    features = GaussianKernel(np.array([[-1.0], [0.0], [1.0]]), sigma=0.7)
    return GaussianLinearPolicy(features, mu=mu, sigma=sigma)


def _episodes(rng, n=6, t=4, policy=None) -> Episodes:
    policy = _policy() if policy is None else policy
    states = rng.uniform(-1.5, 1.5, size=(n, t + 1, 1))
    actions = policy.sample(states[:, :-1].reshape(-1, 1), rng).reshape(n, t, 1)
    rewards = rng.uniform(0.0, 1.0, size=(n, t))
    logp = importance.target_log_probs(policy, Episodes(states, actions, rewards))
    return Episodes(states, actions, rewards, logp_behavior=logp)


def _book_update(ep: Episodes, policy, w_step: np.ndarray, nu: float):
    """The book's AIW formulas (§8.2.3) with the double sum over (t, t') written out."""
    n, t = ep.n_episodes, ep.horizon
    b = policy.n_basis
    gram, rhs, num, den = np.zeros((b, b)), np.zeros(b), 0.0, 0.0
    for i in range(n):
        phi = policy.features(ep.states[i, :-1])
        for tt in range(t):
            g = GAMMA**tt * ep.rewards[i, tt]
            den += g * w_step[i, tt] ** nu
            for tp in range(t):
                w = w_step[i, max(tt, tp)] ** nu
                gram += g * w * np.outer(phi[tp], phi[tp])
                rhs += g * w * ep.actions[i, tp, 0] * phi[tp]
    mu = np.linalg.solve(gram, rhs)
    for i in range(n):
        phi = policy.features(ep.states[i, :-1])
        for tt in range(t):
            g = GAMMA**tt * ep.rewards[i, tt]
            for tp in range(t):
                w = w_step[i, max(tt, tp)] ** nu
                num += g * w * (ep.actions[i, tp, 0] - phi[tp] @ mu) ** 2
    return mu, np.sqrt(num / (t * den))


@pytest.mark.parametrize("nu", [0.0, 0.5, 1.0])
def test_aiw_update_equals_the_book_double_sum(nu):
    rng = np.random.default_rng(0)
    ep = _episodes(rng)
    log_w = np.cumsum(rng.normal(0, 0.3, size=(ep.n_episodes, ep.horizon)), axis=1)
    policy = _policy()
    fit = rwr_update(ep, policy, GAMMA, log_w, nu)
    mu, sigma = _book_update(ep, policy, np.exp(log_w), nu)
    np.testing.assert_allclose(fit.mu[:, 0], mu, rtol=1e-9)
    assert fit.sigma == pytest.approx(sigma, rel=1e-9)


def test_on_policy_update_is_the_return_weighted_least_squares():
    rng = np.random.default_rng(1)
    ep = _episodes(rng)
    policy = _policy()
    fit = rwr_update(ep, policy, GAMMA)
    returns = ep.returns(GAMMA)
    phi = policy.features(ep.states[:, :-1].reshape(-1, 1))
    a = ep.actions.reshape(-1)
    weights = np.repeat(returns, ep.horizon)
    # Weighted least squares through the square-root-weighted ordinary problem.
    root = np.sqrt(weights)
    mu, *_ = np.linalg.lstsq(root[:, None] * phi, root * a, rcond=None)
    np.testing.assert_allclose(fit.mu[:, 0], mu, rtol=1e-8)
    var = np.sum(weights * (a - phi @ mu) ** 2) / (ep.horizon * returns.sum())
    assert fit.sigma == pytest.approx(np.sqrt(var), rel=1e-9)


def test_ridge_adds_a_relative_multiple_of_the_mean_diagonal():
    rng = np.random.default_rng(2)
    ep = _episodes(rng)
    policy = _policy()
    returns = ep.returns(GAMMA)
    phi = policy.features(ep.states[:, :-1].reshape(-1, 1))
    a = ep.actions.reshape(-1)
    weights = np.repeat(returns, ep.horizon)
    gram = phi.T @ (weights[:, None] * phi)
    lam = 0.3
    added = lam * np.trace(gram) / gram.shape[0]
    mu = np.linalg.solve(gram + added * np.eye(gram.shape[0]), phi.T @ (weights * a))
    fit = rwr_update(ep, policy, GAMMA, ridge=lam)
    np.testing.assert_allclose(fit.mu[:, 0], mu, rtol=1e-8)
    assert fit.ridge == pytest.approx(added)
    plain = rwr_update(ep, policy, GAMMA, ridge=0.0)
    assert np.linalg.norm(fit.mu) < np.linalg.norm(plain.mu)
    with pytest.raises(ValueError, match="ridge"):
        rwr_update(ep, policy, GAMMA, ridge=-1.0)


def test_equal_returns_give_maximum_likelihood():
    rng = np.random.default_rng(2)
    ep = _episodes(rng, n=8, t=5)
    ep = ep.replace(rewards=np.full(ep.rewards.shape, 0.3))
    policy = _policy()
    fit = rwr_update(ep, policy, GAMMA)
    phi = policy.features(ep.states[:, :-1].reshape(-1, 1))
    a = ep.actions.reshape(-1)
    mu, *_ = np.linalg.lstsq(phi, a, rcond=None)
    np.testing.assert_allclose(fit.mu[:, 0], mu, rtol=1e-8)
    assert fit.sigma == pytest.approx(np.sqrt(np.mean((a - phi @ mu) ** 2)), rel=1e-9)


def test_nu_zero_is_niw_and_nu_one_is_piw():
    rng = np.random.default_rng(3)
    rewards = rng.uniform(0, 1, size=(5, 6))
    log_w = np.cumsum(rng.normal(0, 0.5, size=(5, 6)), axis=1)
    c0, d0 = aiw_coefficients(rewards, GAMMA, log_w, 0.0)
    cn, dn = aiw_coefficients(rewards, GAMMA, None)
    returns = np.sum(rewards * GAMMA ** np.arange(6), axis=1)
    np.testing.assert_allclose(c0, np.repeat(returns[:, None], 6, axis=1))
    np.testing.assert_allclose(c0, cn)
    np.testing.assert_allclose(d0, dn)
    c1, _ = aiw_coefficients(rewards, GAMMA, log_w, 1.0)
    w = np.exp(log_w - log_w.max())
    g = rewards * GAMMA ** np.arange(6)
    expected = np.array(
        [[sum(g[i, t] * w[i, max(t, tp)] for t in range(6)) for tp in range(6)] for i in range(5)]
    )
    np.testing.assert_allclose(c1, expected, rtol=1e-12)


def test_episodic_weights_use_the_whole_episode_ratio():
    rng = np.random.default_rng(4)
    rewards = rng.uniform(0, 1, size=(4, 3))
    log_w = rng.normal(size=(4, 3))
    c, _ = aiw_coefficients(rewards, GAMMA, log_w, scheme="episodic")
    returns = np.sum(rewards * GAMMA ** np.arange(3), axis=1)
    w_t = np.exp(log_w[:, -1] - log_w[:, -1].max())
    np.testing.assert_allclose(c, np.repeat((returns * w_t)[:, None], 3, axis=1))


def test_huge_log_weights_do_not_overflow():
    rng = np.random.default_rng(5)
    ep = _episodes(rng)
    log_w = np.cumsum(rng.normal(0, 1, size=(ep.n_episodes, ep.horizon)), axis=1) + 2000.0
    fit = rwr_update(ep, _policy(), GAMMA, log_w, 1.0)
    ref = rwr_update(ep, _policy(), GAMMA, log_w - 2000.0, 1.0)
    np.testing.assert_allclose(fit.mu, ref.mu, rtol=1e-9)
    assert np.isfinite(fit.sigma)


def test_negative_rewards_raise_with_the_index():
    rng = np.random.default_rng(6)
    ep = _episodes(rng)
    rewards = ep.rewards.copy()
    rewards[2, 1] = -0.1
    with pytest.raises(ValueError, match=r"non-negative.*\(2, 1\)"):
        rwr_update(ep.replace(rewards=rewards), _policy(), GAMMA)
    with pytest.raises(ValueError, match="sum to 0"):
        rwr_update(ep.replace(rewards=np.zeros_like(rewards)), _policy(), GAMMA)


def test_iwcv_score_of_the_behaviour_policy_is_the_mean_return():
    rng = np.random.default_rng(7)
    policy = _policy(mu=[[0.3], [-0.2], [0.1]])
    ep = _episodes(rng, policy=policy)
    mean_return = float(np.mean(ep.returns(GAMMA)))
    assert iwcv_score(ep, policy, GAMMA) == pytest.approx(mean_return)
    assert iwcv_score(ep, policy, GAMMA, normalize=False) == pytest.approx(mean_return)


def test_choose_nu_on_policy_data_ties_to_the_smallest():
    rng = np.random.default_rng(8)
    policy = _policy()
    ep = _episodes(rng, n=10, policy=policy)
    nu, scores = choose_nu(ep, [10], policy, GAMMA, rng=np.random.default_rng(0))
    # One batch of the current policy: all weights are 1, every nu fits the same.
    np.testing.assert_allclose(scores, scores[0])
    assert nu == 0.0


# ----------------------------------------------------------------- driver
class _ReachZero:
    """s' = s + a + noise on [-2, 2]; reward exp(-s'^2): non-negative, best a = -s."""

    def __init__(self, negative: bool = False) -> None:
        self.negative = negative

    def rollout(self, policy, n, horizon, rng):
        s = np.zeros((n, horizon + 1, 1))
        a = np.zeros((n, horizon, 1))
        s[:, 0, 0] = rng.uniform(-1.0, 1.0, n)
        for t in range(horizon):
            a[:, t] = policy.sample(s[:, t], rng)
            s[:, t + 1] = np.clip(s[:, t] + a[:, t] + 0.05 * rng.standard_normal((n, 1)), -2, 2)
        r = np.exp(-(s[:, 1:, 0] ** 2)) - (1.5 if self.negative else 0.0)
        return Episodes(s, a, r)


@pytest.mark.parametrize("nu", [0.0, 1.0, "iwcv"])
def test_driver_improves_and_is_deterministic(nu):
    kwargs = dict(n_iterations=6, n_episodes=10, horizon=5, gamma=GAMMA, nu=nu, test_episodes=20)
    result = rwr(_ReachZero(), _policy(sigma=1.0), rng=np.random.default_rng(0), **kwargs)
    again = rwr(_ReachZero(), _policy(sigma=1.0), rng=np.random.default_rng(0), **kwargs)
    np.testing.assert_array_equal(result.params, again.params)
    assert result.params.shape == (7, 4)
    assert result.test_returns[-1] > result.test_returns[0]


def test_driver_on_policy_rwr_and_callback_nu():
    seen = []
    rwr(_ReachZero(), _policy(sigma=1.0), n_iterations=3, n_episodes=10, horizon=5,
        gamma=GAMMA, rng=np.random.default_rng(1), nu="iwcv",
        callback=lambda step: seen.append(step.info["nu"]))  # fmt: skip
    assert len(seen) == 3 and all(len(v) == 1 and v[0] in (0, 0.25, 0.5, 0.75, 1) for v in seen)
    result = rwr(_ReachZero(), _policy(sigma=1.0), n_iterations=3, n_episodes=5, horizon=5,
                 gamma=GAMMA, rng=np.random.default_rng(1), reuse=None)  # fmt: skip
    assert list(result.n_samples) == [5, 5, 5]


def test_driver_refuses_negative_rewards():
    with pytest.raises(ValueError, match="non-negative"):
        rwr(_ReachZero(negative=True), _policy(), n_iterations=1, n_episodes=4, horizon=3,
            gamma=GAMMA, rng=np.random.default_rng(0))  # fmt: skip


def test_independent_policies_update_each_subsystem_on_its_reward():
    class TwoAxes(_ReachZero):
        def rollout(self, policy, n, horizon, rng):
            s = np.zeros((n, horizon + 1, 2))
            a = np.zeros((n, horizon, 2))
            s[:, 0] = rng.uniform(-1.0, 1.0, (n, 2))
            for t in range(horizon):
                a[:, t] = policy.sample(s[:, t], rng)
                s[:, t + 1] = np.clip(s[:, t] + a[:, t], -2, 2)
            return Episodes(s, a, self.subsystem_rewards_of(s).sum(axis=0))

        @staticmethod
        def subsystem_rewards_of(states):
            return np.moveaxis(np.exp(-(states[:, 1:, :] ** 2)), -1, 0)

        def subsystem_rewards(self, episodes):
            return self.subsystem_rewards_of(episodes.states)

    joint = IndependentPolicies([_policy(sigma=1.0), _policy(sigma=1.0)], [[0], [1]])
    result = rwr(TwoAxes(), joint, n_iterations=5, n_episodes=10, horizon=5, gamma=GAMMA,
                 rng=np.random.default_rng(0), nu=0.5, test_episodes=20)  # fmt: skip
    assert result.params.shape == (6, 8)
    assert result.test_returns[-1] > result.test_returns[0]
    lp = joint.log_prob(np.zeros((3, 2)), np.ones((3, 2)))
    single = joint.policies[0].log_prob(np.zeros((3, 1)), np.ones((3, 1)))
    np.testing.assert_allclose(lp, 2 * single)
