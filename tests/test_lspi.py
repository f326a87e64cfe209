"""LSPI (book ch. 2) against exact answers on a small chain walk."""

import numpy as np
import pytest

from statrl_drake.data import Episodes
from statrl_drake.features import ConstantFeature, FeatureConcat, GaussianKernel, StateActionCopy
from statrl_drake.policies import GibbsPolicy, GreedyPolicy, TabularPolicy
from statrl_drake.value import (
    CrossValidation,
    IllConditionedWarning,
    bellman_design,
    cross_validate,
    fit_q,
    policy_iteration,
    solve_q,
)
from statrl_drake.value.solvers import lasso_clarabel, lasso_coordinate_descent

S, A, GAMMA = 10, 2, 0.9


def chain(success=0.9):
    """The 10-state chain of §4.2.4: L/R succeed w.p. 0.9, else move the other way."""
    p = np.zeros((S, A, S))
    for s in range(S):
        left, right = max(s - 1, 0), min(s + 1, S - 1)
        p[s, 0, left] += success
        p[s, 0, right] += 1 - success
        p[s, 1, right] += success
        p[s, 1, left] += 1 - success
    r = np.zeros((S, A, S))
    r[:, :, [0, S - 1]] = 1.0
    return p, r


def exact_q(p, r, table):
    r_sa = (p * r).sum(axis=2).ravel()
    p_pi = np.einsum("sat,tb->satb", p, table).reshape(S * A, S * A)
    return np.linalg.solve(np.eye(S * A) - GAMMA * p_pi, r_sa).reshape(S, A)


def proportional_samples(p, r, per_pair=10):
    """Horizon-1 episodes whose next-state frequencies equal p exactly (p in tenths)."""
    states, actions, rewards = [], [], []
    for s in range(S):
        for a in range(A):
            counts = np.rint(p[s, a] * per_pair).astype(int)
            for s_next in np.repeat(np.arange(S), counts):
                states.append([s + 1.0, s_next + 1.0])
                actions.append([a])
                rewards.append([r[s, a, s_next]])
    return Episodes(np.array(states)[:, :, None], np.array(actions), np.array(rewards), n_actions=A)


def tabular_features():
    """Gaussian kernels narrow enough to be indicators of the 10 states: Q is representable."""
    return StateActionCopy(GaussianKernel(np.arange(1.0, S + 1), sigma=0.05), A)


def q_table(features, theta):
    return features.q_values(np.arange(1.0, S + 1)[:, None], theta)


@pytest.mark.parametrize("estimator", ["bellman_residual", "fixed_point"])
def test_recovers_exact_q_of_a_fixed_policy(estimator):
    p, r = chain()
    table = np.random.default_rng(0).dirichlet(np.ones(A), size=S)
    features = tabular_features()
    fit = fit_q(proportional_samples(p, r), features, TabularPolicy(table), GAMMA, estimator)
    np.testing.assert_allclose(q_table(features, fit.theta), exact_q(p, r, table), atol=1e-8)


def test_sampled_q_converges_to_exact_q():
    p, r = chain()
    table = np.full((S, A), 0.5)
    rng = np.random.default_rng(1)
    n, horizon = 4000, 10
    s = rng.integers(0, S, n)
    states, actions, rewards = [s], [], []
    for _ in range(horizon):
        a = rng.integers(0, A, n)
        s_next = (rng.random(n)[:, None] >= np.cumsum(p[s, a], axis=1)).sum(axis=1)
        actions.append(a)
        rewards.append(r[s, a, s_next])
        states.append(s_next)
        s = s_next
    episodes = Episodes(
        np.array(states).T[:, :, None] + 1.0, np.array(actions).T, np.array(rewards).T, n_actions=A
    )
    features = tabular_features()
    fit = fit_q(episodes, features, TabularPolicy(table), GAMMA)
    error = np.abs(q_table(features, fit.theta) - exact_q(p, r, table)).max()
    # ~2000 samples per (s, a); Q ranges over [0, 10]: a few percent is the sampling noise.
    assert error < 0.25


def test_offline_policy_iteration_finds_the_optimal_policy():
    p, r = chain()
    q = np.zeros((S, A))
    for _ in range(2000):  # value iteration to machine precision
        q = (p * r).sum(2) + GAMMA * p @ q.max(axis=1)
    features = tabular_features()
    result = policy_iteration(
        features, GAMMA, episodes=proportional_samples(p, r), rule="greedy", max_iterations=30
    )
    assert result.converged
    learned = result.policy.sample(np.arange(1.0, S + 1)[:, None])
    np.testing.assert_array_equal(learned, q.argmax(axis=1))
    np.testing.assert_allclose(q_table(features, result.theta), q, atol=1e-6)


def test_on_policy_iteration_uses_collect_and_records_history():
    p, r = chain()
    samples = proportional_samples(p, r)
    calls = []

    def collect(policy, iteration):
        calls.append(iteration)
        return samples

    result = policy_iteration(
        tabular_features(),
        GAMMA,
        collect=collect,
        rule="gibbs",
        tau=lambda it: 1.0 / it,
        max_iterations=4,
        tol=0.0,
    )
    assert calls == [1, 2, 3, 4] and len(result.thetas) == 4 and len(result.returns) == 4
    assert isinstance(result.policy, GibbsPolicy) and result.policy.tau == 0.25


def test_lasso_coordinate_descent_matches_clarabel():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(200, 12))
    y = x[:, :3] @ np.array([1.0, -2.0, 0.5]) + 0.1 * rng.normal(size=200)
    for lam in [1e-3, 1e-1, 1.0]:
        cd = lasso_coordinate_descent(x.T @ x, x.T @ y, 200, lam)
        qp = lasso_clarabel(x.T @ x, x.T @ y, 200, lam)
        np.testing.assert_allclose(cd, qp, atol=1e-6)
    sparse = lasso_coordinate_descent(x.T @ x, x.T @ y, 200, 0.5)
    assert np.count_nonzero(sparse) < 12


def test_ridge_and_lasso_shrink():
    p, r = chain()
    features = StateActionCopy(
        FeatureConcat([GaussianKernel([1, 5, 10], 3.0), ConstantFeature()]), A
    )
    design = bellman_design(
        proportional_samples(p, r), features, TabularPolicy(np.full((S, A), 0.5)), GAMMA
    )
    plain = solve_q(design).theta
    ridge = solve_q(design, regularizer="ridge", lam=1.0).theta
    expected = np.linalg.solve(
        design.psi.T @ design.psi / design.n + np.eye(8), design.psi.T @ design.rewards / design.n
    )
    np.testing.assert_allclose(ridge, expected, rtol=1e-10)
    assert np.linalg.norm(ridge) < np.linalg.norm(plain)
    assert np.abs(solve_q(design, regularizer="lasso", lam=100.0).theta).max() < 1e-8
    fp = solve_q(design, "fixed_point", "lasso", lam=0.0).theta
    np.testing.assert_allclose(fp, solve_q(design, "fixed_point").theta, atol=1e-6)


def test_cross_validation_prefers_unbiased_fit_on_exact_data():
    p, r = chain()
    samples = proportional_samples(p, r, per_pair=10)
    # Repeat the exact data so each fold still holds every (s, a) pair's transitions.
    episodes = Episodes.concatenate([samples] * 5)
    policy = TabularPolicy(np.full((S, A), 0.5))
    cv = cross_validate(
        episodes,
        lambda sigma: StateActionCopy(GaussianKernel(np.arange(1.0, S + 1), sigma), A),
        policy,
        GAMMA,
        sigmas=[0.05, 5.0],
        lams=[0.0, 1.0],
        n_folds=5,
        rng=np.random.default_rng(0),
    )
    assert cv.scores.shape == (2, 2)
    assert (cv.best_sigma, cv.best_lam) == (0.05, 0.0)


def test_policy_iteration_with_cv_records_choices():
    p, r = chain()
    samples = Episodes.concatenate([proportional_samples(p, r)] * 3)
    spec = CrossValidation(
        lambda sigma: StateActionCopy(GaussianKernel(np.arange(1.0, S + 1), sigma), A),
        sigmas=[0.05, 2.0],
        lams=[0.0, 0.1],
        n_folds=3,
    )
    result = policy_iteration(
        spec.feature_factory(0.05),
        GAMMA,
        episodes=samples,
        regularizer="ridge",
        cv=spec,
        max_iterations=3,
    )
    assert len(result.selected) == result.n_iterations


def test_ill_conditioned_system_warns_and_stays_finite():
    p, r = chain()
    samples = proportional_samples(p, r)
    only_left = samples[np.asarray(samples.actions[:, 0, 0] == 0)]
    with pytest.warns(IllConditionedWarning, match="ill-conditioned"):
        fit = fit_q(only_left, tabular_features(), GreedyPolicy(tabular_features()), GAMMA)
    assert np.all(np.isfinite(fit.theta)) and fit.jitter > 0


def test_bad_inputs():
    p, r = chain()
    samples = proportional_samples(p, r)
    policy = TabularPolicy(np.full((S, A), 0.5))
    with pytest.raises(ValueError, match="gamma"):
        fit_q(samples, tabular_features(), policy, 1.5)
    with pytest.raises(ValueError, match="estimator"):
        fit_q(samples, tabular_features(), policy, GAMMA, estimator="magic")
    with pytest.raises(ValueError, match="actions"):
        fit_q(samples, StateActionCopy(GaussianKernel([1.0], 1.0), 3), policy, GAMMA)
    continuous = Episodes(np.zeros((2, 3, 1)), np.zeros((2, 2, 1)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="discrete"):
        fit_q(continuous, tabular_features(), policy, GAMMA)
    with pytest.raises(ValueError, match="exactly one"):
        policy_iteration(tabular_features(), GAMMA)


def test_pooled_next_state_term_matches_a_direct_group_mean():
    from statrl_drake.value.lspi import _group_mean

    rng = np.random.default_rng(5)
    keys = rng.integers(0, 4, size=(400, 2)).astype(float)
    keys[::7, 0] = rng.normal(size=keys[::7].shape[0])  # some unique rows among repeated ones
    values = rng.normal(size=(400, 3))
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    expected = np.array([values[inverse == g].mean(axis=0) for g in range(inverse.max() + 1)])
    np.testing.assert_allclose(_group_mean(keys, values), expected[inverse], atol=1e-14)
    distinct, first = rng.normal(size=(50, 2)), values[:50]
    assert _group_mean(distinct, first) is first


def test_policy_iteration_lives_only_in_value_iteration():
    """The loop is imported from value.iteration or value; the old paths through value.lspi
    and value.robust (module hooks that closed an import cycle) are gone."""
    from statrl_drake import value
    from statrl_drake.value import iteration, lspi, robust

    assert value.policy_iteration is iteration.policy_iteration
    assert value.lapi is iteration.lapi
    for module, name in [(lspi, "policy_iteration"), (lspi, "PolicyIterationResult"),
                         (robust, "lapi")]:  # fmt: skip
        with pytest.raises(AttributeError):
            getattr(module, name)


def _random_batch(seed=3, n=60, horizon=8):
    """Continuous two-dimensional states, three actions and behaviour log-probabilities."""
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(n, horizon + 1, 2))
    actions = rng.integers(0, 3, size=(n, horizon))
    rewards = rng.normal(size=(n, horizon))
    logp = np.full((n, horizon), np.log(1.0 / 3.0))
    ep = Episodes(states, actions, rewards, n_actions=3, logp_behavior=logp)
    features = StateActionCopy(GaussianKernel(rng.normal(size=(5, 2)), sigma=0.8), 3)
    return ep, features, GibbsPolicy(features, rng.normal(size=15), tau=0.5)


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"estimator": "fixed_point"},
        {"regularizer": "ridge", "lam": 0.1},
        {"regularizer": "lasso", "lam": 0.01},
        {"estimator": "fixed_point", "regularizer": "lasso", "lam": 0.01},
        {"importance": "adaptive", "nu": 0.5},
        {"importance": "adaptive", "nu": 0.5, "estimator": "fixed_point"},
        {"pool_same_state_action": False},
    ],
)
def test_fit_q_in_kept_buffers_equals_design_then_solve(options):
    """fit_q builds phi and psi in buffers kept between calls and scales weighted rows in
    place: the same bits as bellman_design + solve_q, call after call."""
    from statrl_drake.value import lspi

    ep, features, policy = _random_batch()
    design_args = {k: options[k] for k in ("pool_same_state_action", "importance", "nu")
                   if k in options}  # fmt: skip
    solve_args = {k: v for k, v in options.items() if k not in design_args}
    design = bellman_design(ep, features, policy, GAMMA, **design_args)
    expected = solve_q(design, **solve_args).theta
    fits = [fit_q(ep, features, policy, GAMMA, **options) for _ in range(3)]
    kept = [b for pair in lspi._workspace.values() for b in pair]
    assert kept, "the squared-loss path keeps its buffers"
    for fit in fits:
        np.testing.assert_array_equal(fit.theta, expected)
        assert not any(np.shares_memory(fit.theta, b) for b in kept)
    # a later call (other data of the same shape) leaves the earlier fits untouched
    theta0 = fits[0].theta.copy()
    ep2, _, _ = _random_batch(seed=4)
    fit_q(ep2, features, policy, GAMMA, **options)
    np.testing.assert_array_equal(fits[0].theta, theta0)


def test_fit_q_from_threads_at_once_gives_each_its_own_answer():
    """Concurrent calls of one shape never share a kept buffer."""
    from concurrent.futures import ThreadPoolExecutor

    batches = [_random_batch(seed=s) for s in range(6)]
    expected = [solve_q(bellman_design(e, f, p, GAMMA)).theta for e, f, p in batches]
    with ThreadPoolExecutor(4) as pool:
        for _ in range(5):
            got = list(pool.map(lambda b: fit_q(b[0], b[1], b[2], GAMMA).theta, batches))
            for g, e in zip(got, expected, strict=True):
                np.testing.assert_array_equal(g, e)


def test_fit_q_keeps_at_most_its_workspace_budget(monkeypatch):
    from statrl_drake.value import lspi

    monkeypatch.setattr(lspi, "_WORKSPACE_BYTES", 2 * 60 * 8 * 15 * 8)  # one (480, 15) pair
    monkeypatch.setattr(lspi, "_workspace", {})
    ep, features, policy = _random_batch()
    fit_q(ep, features, policy, GAMMA)
    assert list(lspi._workspace) == [(480, 15)]
    short, _, _ = _random_batch(horizon=4)
    fit_q(short, features, policy, GAMMA)  # the newer shape replaces the older one
    assert list(lspi._workspace) == [(240, 15)]
    long, _, _ = _random_batch(horizon=20)  # larger than the budget: allocated per call
    theta = fit_q(long, features, policy, GAMMA).theta
    assert list(lspi._workspace) == [(240, 15)]
    np.testing.assert_array_equal(
        theta, solve_q(bellman_design(long, features, policy, GAMMA)).theta
    )
