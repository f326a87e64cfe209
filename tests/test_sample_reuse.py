"""Off-policy LSPI, IWCV and SRPI (book ch. 4) against closed forms and exact MDP answers."""

import warnings

import numpy as np
import pytest

from statrl_drake import importance as iw
from statrl_drake.envs import chain_walk_ch4
from statrl_drake.envs.chain import chain_walk
from statrl_drake.envs.classic import BookPendulum
from statrl_drake.features import (
    ConstantFeature,
    FeatureConcat,
    GaussianKernel,
    StateActionCopy,
    gaussian_grid_centers,
)
from statrl_drake.policies import GibbsPolicy, TabularPolicy
from statrl_drake.value import (
    IllConditionedWarning,
    ReuseStore,
    bellman_design,
    fit_q,
    generalization_error,
    importance_weighted_cv,
    policy_iteration,
    srpi,
)

ESTIMATORS = ("bellman_residual", "fixed_point")


def _random_table(rng, n_states=10, low=0.05):
    p = rng.uniform(low, 1.0 - low, size=n_states)
    return TabularPolicy(np.column_stack([p, 1.0 - p]))


def _chain_features():
    # Narrower kernels than the book's sigma = 10: a well-conditioned basis, so fits that
    # differ only in summation order agree to ~1e-12.
    return StateActionCopy(
        FeatureConcat([GaussianKernel([1, 4, 7, 10], 2.0), ConstantFeature()]), 2
    )


def _off_policy_data(seed=0, n=30, horizon=10):
    rng = np.random.default_rng(seed)
    mdp = chain_walk_ch4()
    behavior, target = _random_table(rng), _random_table(rng)
    return mdp, behavior, target, mdp.rollout(behavior, n, horizon, rng)


# ------------------------------------------------------------------ weights
def test_per_decision_weights_factor_the_episodic_weight_per_step():
    rng = np.random.default_rng(3)
    target, behavior = np.log(rng.uniform(0.1, 1, (6, 8))), np.log(rng.uniform(0.1, 1, (6, 8)))
    pd = iw.log_step_weights(target, behavior, "per_decision")
    ep = iw.log_step_weights(target, behavior, "episodic")
    ratio = np.exp(target - behavior)
    np.testing.assert_allclose(np.exp(pd), np.cumprod(ratio, axis=1), rtol=1e-12)
    # Each step multiplies in exactly its own ratio; the last step's weight is the episode's.
    np.testing.assert_allclose(np.exp(np.diff(pd, axis=1)), ratio[:, 1:], rtol=1e-12)
    np.testing.assert_allclose(ep, np.repeat(pd[:, -1:], 8, axis=1), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(iw.log_step_weights(target, behavior, "adaptive", 0.0), 0.0)
    np.testing.assert_allclose(iw.log_step_weights(target, behavior, "adaptive", 0.3), 0.3 * pd)
    with pytest.raises(ValueError, match="flattening"):
        iw.log_step_weights(target, behavior, "per_decision", 0.5)


@pytest.mark.parametrize("estimator", ESTIMATORS)
def test_weighted_fits_are_the_weighted_least_squares_formulas(estimator):
    _, behavior, target, data = _off_policy_data()
    features = _chain_features()
    for scheme, nu in (("episodic", 1.0), ("per_decision", 1.0), ("adaptive", 0.4)):
        design = bellman_design(data, features, target, 0.9, importance=scheme, nu=nu)
        logp = iw.target_log_probs(target, data)
        w = np.exp(iw.log_step_weights(logp, data.logp_behavior, scheme, nu)).T.reshape(-1)
        np.testing.assert_allclose(design.weights, w / w.mean(), rtol=1e-12)
        left = design.psi if estimator == "bellman_residual" else design.phi
        expected = np.linalg.solve(
            left.T @ (w[:, None] * design.psi), left.T @ (w * design.rewards)
        )
        theta = fit_q(data, features, target, 0.9, estimator, importance=scheme, nu=nu).theta
        np.testing.assert_allclose(theta, expected, rtol=1e-9, atol=1e-10)


def test_episodic_equals_per_decision_for_one_step_episodes():
    _, _, target, data = _off_policy_data(n=200, horizon=1)
    features = _chain_features()
    a = fit_q(data, features, target, 0.9, importance="episodic").theta
    b = fit_q(data, features, target, 0.9, importance="per_decision").theta
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("estimator", ESTIMATORS)
def test_nu_zero_is_plain_lspi_exactly(estimator):
    _, _, target, data = _off_policy_data()
    features = _chain_features()
    plain = fit_q(data, features, target, 0.9, estimator).theta
    aiw = fit_q(data, features, target, 0.9, estimator, importance="adaptive", nu=0.0).theta
    np.testing.assert_array_equal(aiw, plain)
    store = ReuseStore(features)
    store.add(data)
    np.testing.assert_allclose(store.fit(target, 0.9, 0.0, estimator), plain, rtol=1e-10)


def test_on_policy_weights_are_exactly_one():
    rng = np.random.default_rng(4)
    mdp = chain_walk_ch4()
    features = StateActionCopy(GaussianKernel([1, 5, 10], 10.0), 2)
    policy = GibbsPolicy(features, rng.normal(size=6), tau=0.5)
    data = mdp.rollout(policy, 40, 10, rng)
    design = bellman_design(data, features, policy, 0.9, importance="per_decision")
    assert np.all(design.weights == 1.0)
    store = ReuseStore(features)
    store.add(data)
    assert np.all(store.evaluate(policy).log_w == 0.0)
    np.testing.assert_array_equal(
        fit_q(data, features, policy, 0.9, importance="per_decision").theta,
        fit_q(data, features, policy, 0.9).theta,
    )


def test_on_policy_weights_of_a_continuous_task_are_one_to_rounding():
    # The behaviour log-probabilities were computed step by step during the rollout, the
    # target's in one batch over all stored states: BLAS blocks differ, so the two agree
    # to rounding (a few ulp), not bit for bit.
    env = BookPendulum()
    features = env.book_features()
    rng = np.random.default_rng(5)
    policy = GibbsPolicy(features, rng.normal(size=features.n_features))
    data = env.rollout(policy, 20, 100, rng)
    store = ReuseStore(features)
    store.add(data)
    assert np.max(np.abs(store.evaluate(policy).log_w)) < 1e-12


def test_adaptive_weights_stay_finite_on_long_horizons():
    env = BookPendulum()
    features = env.book_features()
    rng = np.random.default_rng(6)
    behavior = GibbsPolicy(features, rng.normal(size=features.n_features), tau=0.3)
    target = GibbsPolicy(features, rng.normal(size=features.n_features), tau=0.3)
    data = env.rollout(behavior, 20, 1000, rng)
    # Weights far below the smallest float (log w ~ -T KL) and, with the behaviour's
    # log-probabilities shifted down by 3 per step, far above the largest.
    low = data
    high = data.replace(logp_behavior=data.logp_behavior - 3.0)
    for episodes, extreme in ((low, lambda lw: lw.min() < -745), (high, lambda lw: lw.max() > 710)):
        log_w = iw.log_per_decision_weights(
            iw.target_log_probs(target, episodes), episodes.logp_behavior
        )
        assert extreme(log_w)  # a plain exp() underflows to 0 or overflows to inf here
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            theta = fit_q(episodes, features, target, 0.95, importance="per_decision").theta
            store = ReuseStore(features)
            store.add(episodes)
            cv = store.iwcv(target, 0.95, rng=np.random.default_rng(0))
            again = store.fit(target, 0.95, 1.0)
        assert np.all(np.isfinite(theta)) and np.all(np.isfinite(cv.thetas))
        assert np.all(np.isfinite(cv.log_scores)) and np.all(np.isfinite(again))


# ------------------------------------------------------------------ IWCV and G
def test_generalization_error_is_zero_at_the_true_q_and_matches_monte_carlo():
    mdp = chain_walk_ch4()
    rng = np.random.default_rng(7)
    policy = _random_table(rng)
    one_hot = StateActionCopy(GaussianKernel(np.arange(1, 11), 0.05), 2)
    _, q = mdp.policy_evaluation(policy)
    assert generalization_error(mdp, one_hot, policy, q.T.reshape(-1)[_copy_order()], 10) < 1e-20
    features = _chain_features()
    theta = rng.normal(size=features.n_features)
    exact = generalization_error(mdp, features, policy, theta, 5)
    # Monte Carlo of eq. (4.1) with the exact psi and expected reward along sampled paths.
    data = mdp.rollout(policy, 100_000, 5, rng)
    table = mdp.policy_table(policy)
    phi = features.all_actions(mdp.state_labels[:, None])
    psi = phi - mdp.gamma * np.einsum(
        "sak,kb->sab", mdp.transitions, np.einsum("sa,sab->sb", table, phi)
    )
    resid = psi @ theta - mdp.expected_reward()
    s = mdp.state_index(data.states[:, :-1].reshape(-1))
    values = resid[s, data.actions.reshape(-1)] ** 2
    se = values.reshape(100_000, 5).mean(axis=1).std() / np.sqrt(100_000)
    assert abs(values.mean() - exact) < 4 * se


def _copy_order():
    # Q (A, S) raveled action-major -> the copy layout's column j * m + i.
    return np.array([i * 10 + j for j in range(10) for i in range(2)])


def test_iwcv_is_unbiased_for_the_generalization_error():
    # Deterministic transitions: then psi-hat is the exact psi and r(s, a, s') = r(s, a),
    # so the held-out term of IWCV is unbiased for G of the fit on the other folds.
    reward = np.array([1.0, 0.0, 0.0, 0.5])
    mdp = chain_walk(reward, success=1.0, gamma=0.8)
    features = StateActionCopy(GaussianKernel([1.0, 4.0], 1.5), 2)
    rng = np.random.default_rng(8)
    behavior = _random_table(rng, 4, low=0.2)
    target = _random_table(rng, 4, low=0.2)
    n, horizon, k, nus = 10, 4, 5, (0.0, 0.5, 1.0)
    folds = np.arange(n) % k
    diffs = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        for _ in range(400):
            data = mdp.rollout(behavior, n, horizon, rng)
            store = ReuseStore(features)
            store.add(data)
            cv = store.iwcv(target, mdp.gamma, nus, folds=folds)
            g = np.zeros(len(nus))
            for j in range(k):
                train = ReuseStore(features)
                train.add(data[folds != j])
                for i, nu in enumerate(nus):
                    theta = train.fit(target, mdp.gamma, nu)
                    g[i] += generalization_error(mdp, features, target, theta, horizon) / k
            diffs.append(cv.scores - g)
    diffs = np.array(diffs)
    mean, se = diffs.mean(axis=0), diffs.std(axis=0, ddof=1) / np.sqrt(len(diffs))
    assert np.all(np.abs(mean) < 4 * se), (mean, se)


def test_iwcv_fits_match_fit_q_and_choose_from_the_grid():
    _, _, target, data = _off_policy_data(n=30)
    features = _chain_features()
    cv = importance_weighted_cv(data, features, target, 0.9, rng=np.random.default_rng(0))
    assert (
        cv.best_nu in cv.nus
        and cv.log_scores[list(cv.nus).index(cv.best_nu)] == cv.log_scores.min()
    )
    for nu, theta in zip(cv.nus, cv.thetas, strict=True):
        expected = fit_q(data, features, target, 0.9, importance="adaptive", nu=nu).theta
        np.testing.assert_allclose(theta, expected, rtol=1e-9, atol=1e-10)


def test_iwcv_uses_the_split_free_path_for_continuous_states():
    # Continuous states: the fold-sum statistics must equal explicit per-fold fits. Kernels
    # placed where the states are keep the systems well conditioned.
    env = BookPendulum()
    centers = gaussian_grid_centers([0.0, np.pi, 2 * np.pi], [-2.0, 0.0, 2.0])
    features = StateActionCopy(GaussianKernel(centers, 1.5), 3)
    rng = np.random.default_rng(9)
    behavior = GibbsPolicy(features, rng.normal(size=features.n_features))
    target = GibbsPolicy(features, rng.normal(size=features.n_features))
    data = env.rollout(behavior, 10, 50, rng)
    folds = np.arange(10) % 5
    store = ReuseStore(features)
    store.add(data)
    cv = store.iwcv(target, 0.95, (0.0, 0.5, 1.0), folds=folds)
    for i, nu in enumerate((0.0, 0.5, 1.0)):
        scores = []
        for j in range(5):
            theta = fit_q(
                data[folds != j], features, target, 0.95, importance="adaptive", nu=nu
            ).theta
            held = data[folds == j]
            design = bellman_design(held, features, target, 0.95)
            logp = iw.target_log_probs(target, held)
            w = np.exp(iw.log_per_decision_weights(logp, held.logp_behavior)).T.reshape(-1)
            scores.append(np.mean(w * (design.psi @ theta - design.rewards) ** 2))
        np.testing.assert_allclose(cv.scores[i], np.mean(scores), rtol=1e-8)


# ------------------------------------------------------------------ SRPI
class _CountingKernel(GaussianKernel):
    rows = 0

    def __call__(self, states):
        _CountingKernel.rows += np.asarray(states).shape[0]
        return super().__call__(states)


def test_srpi_accumulates_rounds_and_computes_features_once():
    mdp = chain_walk_ch4()
    kernel = _CountingKernel([1, 5, 10], 10.0)
    features = StateActionCopy(kernel, 2)
    rng = np.random.default_rng(10)
    in_collect = [0]
    sizes = []

    def collect(policy, iteration):
        before = _CountingKernel.rows
        batch = mdp.rollout(policy, 5, 10, rng)
        in_collect[0] += _CountingKernel.rows - before
        sizes.append(batch.n_episodes)
        return batch

    _CountingKernel.rows = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        result = srpi(features, 0.9, collect, 6, tau=lambda it: 2.0 * it, rng=rng)
    assert result.store.n_episodes == 30 and result.store.n_batches == 6
    assert [cv.nus.size for cv in result.cv] == [11] * 6
    # Learning evaluated each stored state once: 6 rounds x 5 episodes x 11 states.
    assert _CountingKernel.rows - in_collect[0] == 6 * 5 * 11
    assert len(result.policies) == len(result.nus) == 6 and all(0 <= v <= 1 for v in result.nus)
    assert result.evaluated[1] is result.policies[0]


def test_srpi_with_nu_zero_is_lspi_on_all_rounds_samples():
    mdp = chain_walk_ch4()
    features = _chain_features()

    def run(driver):
        rng = np.random.default_rng(11)
        return driver(lambda policy, it: mdp.rollout(policy, 5, 10, rng))

    tau = lambda it: 2.0 * it  # noqa: E731
    a = run(lambda c: srpi(features, 0.9, c, 4, nu=0.0, tau=tau))
    b = run(
        lambda c: policy_iteration(
            features,
            0.9,
            collect=c,
            rule="gibbs",
            tau=tau,
            max_iterations=4,
            tol=0.0,
            reuse_samples=True,
        )
    )
    np.testing.assert_allclose(np.array(a.thetas), np.array(b.thetas), rtol=1e-9, atol=1e-10)


def test_srpi_is_deterministic_per_seed():
    env = BookPendulum()
    features = env.book_features()

    def run(seed):
        rng = np.random.default_rng(seed)
        initial = GibbsPolicy(features, rng.normal(size=features.n_features))
        return srpi(
            features,
            0.95,
            lambda p, it: env.rollout(p, 5, 30, rng),
            3,
            tau=lambda it: float(it),
            initial_policy=initial,
            rng=rng,
        )

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(np.array(a.thetas), np.array(b.thetas))
    assert a.nus == b.nus
    assert not np.array_equal(np.array(a.thetas), np.array(c.thetas))


def test_bad_inputs():
    _, _, target, data = _off_policy_data()
    features = _chain_features()
    with pytest.raises(ValueError, match="importance"):
        fit_q(data, features, target, 0.9, importance="weighted")
    with pytest.raises(ValueError, match="nu must be in"):
        fit_q(data, features, target, 0.9, importance="adaptive", nu=1.5)
    with pytest.raises(ValueError, match="logp_behavior"):
        fit_q(data.replace(logp_behavior=None), features, target, 0.9, importance="episodic")
    store = ReuseStore(features)
    with pytest.raises(ValueError, match="logp_behavior"):
        store.add(data.replace(logp_behavior=None))
    with pytest.raises(ValueError, match="nu must be"):
        srpi(features, 0.9, lambda p, it: data, 2, nu="cv")
