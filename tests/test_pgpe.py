"""PGPE (ch. 9): the estimators against the toy task's exact gradient, weights, the driver."""

import numpy as np
import pytest

from statrl_drake import importance
from statrl_drake.envs.toy import LinearStateFeatures, LinearToyTask
from statrl_drake.policies import DeterministicLinearPolicy, GaussianPrior
from statrl_drake.rollout import Sampler
from statrl_drake.search.common import DEVIATION_RESET, ascent_step, reset_nonpositive
from statrl_drake.search.pgpe import pgpe, pgpe_gradient

ENV = LinearToyTask()
POLICY = DeterministicLinearPolicy(LinearStateFeatures())
T, GAMMA = 10, 0.9
TARGET = GaussianPrior([-0.8], 1.0)
EXACT = ENV.prior_gradient(-0.8, 1.0, T)
M, N = 400, 100  # runs x episodes per run


def runs(prior, seed):
    """``M`` independent batches of ``N`` episodes drawn under ``prior``."""
    ep = ENV.rollout(POLICY, M * N, T, np.random.default_rng(seed), param_sampler=prior)
    return ep.returns(GAMMA).reshape(M, N), ep.policy_params.reshape(M, N, 1)


def estimates(returns, thetas, baseline, behavior=None, target=TARGET):
    out = []
    for r, th in zip(returns, thetas, strict=True):
        log_w = None
        if behavior is not None:
            log_w = importance.log_prior_ratio(target.log_prob(th), behavior.log_prob(th))
        out.append(pgpe_gradient(r, th, target, baseline, log_w).grad)
    return np.array(out)


def run_pgpe(prior, n_iterations, n_episodes, learning_rate, seed, **options):
    """:func:`pgpe` on the toy task with horizon ``T`` and discount ``GAMMA``."""
    return pgpe(ENV, POLICY, prior, n_iterations=n_iterations, n_episodes=n_episodes,
                horizon=T, gamma=GAMMA, learning_rate=learning_rate,
                rng=np.random.default_rng(seed), **options)  # fmt: skip


@pytest.fixture(scope="module")
def on_policy():
    return runs(TARGET, seed=0)


def assert_unbiased(g, exact, k=4.0):
    """Each component's mean over runs lies within ``k`` standard errors of the truth."""
    se = g.std(axis=0, ddof=1) / np.sqrt(g.shape[0])
    assert np.all(np.abs(g.mean(axis=0) - exact) < k * se), (g.mean(axis=0), exact, se)


def test_plain_and_fixed_baseline_estimators_are_unbiased(on_policy):
    assert_unbiased(estimates(*on_policy, "none"), EXACT)
    assert_unbiased(estimates(*on_policy, 10.0), EXACT)


def test_a_wrong_gradient_would_be_detected(on_policy):
    """The tolerance is tight enough to catch a 20% error in the score."""
    g = estimates(*on_policy, 10.0)
    se = g.std(axis=0, ddof=1) / np.sqrt(M)
    assert np.any(np.abs(0.8 * g.mean(axis=0) - EXACT) > 4.0 * se)


def test_optimal_baseline_cuts_variance_tenfold_with_small_bias(on_policy):
    plain = estimates(*on_policy, "none")
    ob = estimates(*on_policy, "optimal")
    assert np.all(ob.var(axis=0) < plain.var(axis=0) / 10)
    # The baseline is estimated from the same samples: O(1/N) bias, far below plain's spread.
    assert np.all(np.abs(ob.mean(axis=0) - EXACT) < 0.1 * plain.std(axis=0))


def test_optimal_baseline_formula():
    rng = np.random.default_rng(3)
    prior = GaussianPrior([0.3, -1.0], [0.5, 2.0])
    th = prior.sample(7, rng)
    r = rng.normal(size=7)
    log_w = rng.normal(size=7)
    est = pgpe_gradient(r, th, prior, "optimal", log_w)
    w = np.exp(log_w)
    sq = np.sum(prior.grad_log_prob(th) ** 2, axis=1)
    xi = np.sum(r * w**2 * sq) / np.sum(w**2 * sq)
    assert est.baseline == pytest.approx(xi)
    grad = prior.grad_log_prob(th).T @ (w * (r - xi)) / 7
    np.testing.assert_allclose(est.grad, grad)

    # The baseline minimises the trace of the per-sample second moment over xi.
    def spread(x):
        return np.sum((w * (r - x))[:, None] ** 2 * prior.grad_log_prob(th) ** 2)

    assert spread(xi) <= min(spread(xi - 0.01), spread(xi + 0.01))


def test_on_policy_weights_are_exactly_one(on_policy):
    r, th = on_policy[0][0], on_policy[1][0]
    log_w = importance.log_prior_ratio(TARGET.log_prob(th), TARGET.copy().log_prob(th))
    assert np.all(log_w == 0.0)
    for baseline in ("none", "optimal"):
        weighted = pgpe_gradient(r, th, TARGET, baseline, log_w)
        plain = pgpe_gradient(r, th, TARGET, baseline)
        np.testing.assert_array_equal(weighted.grad, plain.grad)
        assert weighted.effective_sample_size == pytest.approx(N)


def test_importance_weighted_estimator_is_unbiased_off_policy():
    behavior = GaussianPrior([-0.4], 1.3)  # wider than the target: finite weight variance
    returns, thetas = runs(behavior, seed=1)
    assert_unbiased(estimates(returns, thetas, "none", behavior), EXACT)
    # Without weights the same samples estimate the gradient at the wrong prior (NIW).
    niw = estimates(returns, thetas, "none")
    se = niw.std(axis=0, ddof=1) / np.sqrt(M)
    assert np.any(np.abs(niw.mean(axis=0) - EXACT) > 4.0 * se)
    iw_ob = estimates(returns, thetas, "optimal", behavior)
    assert np.all(iw_ob.var(axis=0) < estimates(returns, thetas, "none", behavior).var(axis=0) / 5)


def test_weights_stay_finite_for_162_parameters_with_large_shifts():
    rng = np.random.default_rng(4)
    b = 18 * 9
    behavior = GaussianPrior(rng.normal(size=b), 1.0)
    target = GaussianPrior(behavior.eta + 3.0, 0.5)  # 3 deviations off in every coordinate
    th = behavior.sample(1200, rng)
    log_w = importance.log_prior_ratio(target.log_prob(th), behavior.log_prob(th))
    assert np.all(np.isfinite(log_w)) and np.ptp(log_w) > 1000  # exp() would over/underflow
    r = rng.uniform(1, 2, size=1200)
    capped = importance.truncate(log_w, 2.0)
    est = pgpe_gradient(r, th, target, "optimal", capped)
    assert np.all(np.isfinite(est.grad)) and est.max_log_weight <= np.log(2.0) + 1e-12
    with pytest.raises(ValueError, match="overflows"):
        pgpe_gradient(r, th, target, "optimal", log_w - log_w.max() + 800.0)


def test_tau_reset_rule():
    p, n = reset_nonpositive(np.array([1.0, -2.0, 0.5, -0.3, 0.0, 0.7]), slice(3, 6))
    # Only the deviations (after the B = 3 means) are reset; a negative mean is fine.
    np.testing.assert_array_equal(p, [1.0, -2.0, 0.5, DEVIATION_RESET, DEVIATION_RESET, 0.7])
    assert n == 2


def test_driver_resets_a_deviation_driven_negative():
    # A huge plain step drives tau far below zero in the first update.
    res = run_pgpe(GaussianPrior([-0.6], 0.2), 3, 10, 100.0, seed=0, step="plain")
    assert res.resets.sum() >= 1
    assert np.all(res.params[1:, 1] > 0)
    assert DEVIATION_RESET in res.params[1:, 1]


@pytest.mark.parametrize(
    ("variant", "tolerance"),
    [
        (dict(reuse=None), 0.995),
        (dict(reuse=5, importance=True, truncate=2.0), 0.995),
        (dict(reuse="all", importance=True), 0.98),
    ],
)
def test_pgpe_ob_reaches_the_optimal_gain(variant, tolerance):
    """From the poor start eta = -1.6 to the best linear gain theta* = -0.625 (T = 10)."""
    theta_star, j_star = ENV.optimal_linear_gain(T)
    res = run_pgpe(GaussianPrior([-1.6], 1.0), 200, 20, 0.05, seed=1, **variant)
    # The fixed-length step keeps eta jittering around the optimum: average the last 50.
    eta = res.params[-50:, 0].mean()
    assert ENV.expected_return_linear(eta, T) > tolerance * j_star
    assert abs(eta - theta_star) < (0.15 if tolerance > 0.99 else 0.4)
    start = ENV.expected_return_prior(-1.6, 1.0, T)
    assert ENV.expected_return_prior(*res.final_params, T) > start + 1.0


def test_driver_bookkeeping_and_reuse_window():
    res = run_pgpe(GaussianPrior([-1.0], 1.0), 6, 4, 0.1, seed=2, reuse=3, test_episodes=5)
    np.testing.assert_array_equal(res.n_samples, [4, 8, 12, 12, 12, 12])
    assert res.params.shape == (7, 2) and res.test_returns.shape == (7,)
    assert res.gradient_norms.shape == (6,) and res.n_iterations == 6
    # The first update has only on-policy samples: weight 1, ESS = N.
    assert res.effective_sample_sizes[0] == 4 and res.max_log_weights[0] == 0.0
    # Each normalised step has length learning_rate (no tau reset happened).
    steps = np.linalg.norm(np.diff(res.params, axis=0), axis=1)
    np.testing.assert_allclose(steps[res.resets == 0], 0.1)


def test_callback_stops_and_inputs_are_not_modified():
    prior = GaussianPrior([-1.0], 1.0)
    seen = []
    stop_at_4 = lambda step: seen.append(step.iteration) or step.iteration == 4  # noqa: E731
    res = run_pgpe(prior, 50, 4, 0.1, seed=3, callback=stop_at_4)
    assert res.n_iterations == 5 and seen == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(prior.params, [-1.0, 1.0])


def test_same_seed_same_run_and_test_episodes_do_not_change_learning():
    kwargs = dict(
        n_iterations=8, n_episodes=5, horizon=T, gamma=GAMMA, learning_rate=0.1, reuse="all"
    )
    a = pgpe(ENV, POLICY, TARGET, rng=np.random.default_rng(7), **kwargs)
    b = pgpe(ENV, POLICY, TARGET, rng=np.random.default_rng(7), test_episodes=3, **kwargs)
    c = pgpe(ENV, POLICY, TARGET, rng=np.random.default_rng(8), **kwargs)
    np.testing.assert_array_equal(a.params, b.params)
    assert not np.array_equal(a.params, c.params)


def test_bad_inputs_raise_clear_errors():
    r, th = np.ones(3), np.zeros((3, 1))
    with pytest.raises(ValueError, match=r"thetas has shape \(3, 2\), expected \(3, 1\)"):
        pgpe_gradient(r, np.zeros((3, 2)), TARGET)
    with pytest.raises(ValueError, match="baseline"):
        pgpe_gradient(r, th, TARGET, "mean")
    with pytest.raises(ValueError, match="log_weights has shape"):
        pgpe_gradient(r, th, TARGET, "none", np.zeros(2))
    with pytest.raises(ValueError, match="NaN"):
        pgpe_gradient(np.array([1.0, np.nan, 1.0]), th, TARGET)
    with pytest.raises(TypeError, match="GaussianPrior"):
        pgpe_gradient(r, th, prior=(0.0, 1.0))
    with pytest.raises(ValueError, match="tau must be positive"):
        GaussianPrior([0.0], [-1.0])
    kwargs = dict(
        n_iterations=2,
        n_episodes=2,
        horizon=3,
        gamma=GAMMA,
        learning_rate=0.1,
        rng=np.random.default_rng(0),
    )
    with pytest.raises(ValueError, match="reuse"):
        pgpe(ENV, POLICY, TARGET, reuse=0, **kwargs)
    with pytest.raises(ValueError, match="truncate needs importance"):
        pgpe(ENV, POLICY, TARGET, reuse="all", importance=False, truncate=2.0, **kwargs)
    with pytest.raises(ValueError, match="learning_rate"):
        pgpe(ENV, POLICY, TARGET, **{**kwargs, "learning_rate": -1.0})
    with pytest.raises(ValueError, match="prior is over 2 parameters"):
        pgpe(ENV, POLICY, GaussianPrior([0.0, 0.0]), **kwargs)


@pytest.mark.parametrize("baseline", ["none", "optimal", 12.0])
@pytest.mark.parametrize("truncate", [None, 1.5])
def test_driver_window_estimate_equals_pgpe_gradient(baseline, truncate):
    """The driver's fast path (no score matrix) gives pgpe_gradient's numbers."""
    from statrl_drake.search.pgpe import _window_gradient

    rng = np.random.default_rng(6)
    behavior = GaussianPrior(rng.normal(size=5), rng.uniform(0.5, 2.0, size=5))
    target = GaussianPrior(behavior.eta + 0.3, behavior.tau * 0.8)
    th = behavior.sample(40, rng)
    r = rng.normal(size=40)
    log_q = behavior.log_prob(th)
    log_q[-4:] = target.log_prob(th[-4:])  # the newest batch came from the target
    log_w = importance.log_prior_ratio(target.log_prob(th), log_q)
    if truncate is not None:
        log_w = importance.truncate(log_w, truncate)
    reference = pgpe_gradient(r, th, target, baseline, log_w)
    grad, xi, ess, m = _window_gradient(r, th, target, baseline, log_q, slice(36, 40), truncate)
    np.testing.assert_allclose(grad * np.exp(m), reference.grad, rtol=1e-10, atol=1e-12)
    assert xi == pytest.approx(reference.baseline)
    assert ess == pytest.approx(reference.effective_sample_size)
    plain = _window_gradient(r, th, target, baseline, None, slice(0, 0), None)
    np.testing.assert_allclose(plain[0], pgpe_gradient(r, th, target, baseline).grad, atol=1e-12)


def test_driver_reuses_samples_over_162_parameters_without_overflow():
    from statrl_drake.data import Episodes

    class Quadratic:
        """Return -||theta - 1||^2 / B: a rollout that costs nothing."""

        def rollout(self, policy, n, horizon, rng, param_sampler=None):
            th = param_sampler.sample(n, rng)
            r = -np.mean((th - 1.0) ** 2, axis=1, keepdims=True)
            return Episodes(np.zeros((n, 2, 1)), np.zeros((n, 1, 1)), r, policy_params=th)

    policy = DeterministicLinearPolicy(LinearStateFeatures(18), 9)
    res = pgpe(Quadratic(), policy, GaussianPrior(np.zeros(162), 1.0), n_iterations=60,
               n_episodes=3, horizon=1, gamma=0.9, learning_rate=0.5, reuse="all",
               rng=np.random.default_rng(0))  # fmt: skip
    assert np.all(np.isfinite(res.params)) and res.n_samples[-1] == 180
    assert np.ptp(res.max_log_weights) > 0 and np.all(res.effective_sample_sizes >= 1.0)
    assert res.returns[-10:].mean() > res.returns[:10].mean()


def test_gaussian_prior_density_score_and_sampling():
    from scipy.stats import norm

    prior = GaussianPrior([0.5, -1.0, 2.0], [0.3, 1.0, 2.5])
    rng = np.random.default_rng(9)
    th = prior.sample(6, rng)
    np.testing.assert_allclose(
        prior.log_prob(th), norm.logpdf(th, prior.eta, prior.tau).sum(axis=1)
    )
    h, base = 1e-6, prior.params
    numeric = []
    for i in range(6):
        step = np.zeros(6)
        step[i] = h
        up = GaussianPrior.from_params(base + step).log_prob(th)
        down = GaussianPrior.from_params(base - step).log_prob(th)
        numeric.append((up - down) / (2 * h))
    np.testing.assert_allclose(prior.grad_log_prob(th), np.array(numeric).T, atol=1e-6)
    big = prior.sample(200000, rng)
    np.testing.assert_allclose(big.mean(axis=0), prior.eta, atol=0.02)
    np.testing.assert_allclose(big.std(axis=0), prior.tau, rtol=0.01)
    assert isinstance(prior, Sampler)  # the one sampler protocol, sample(n, rng)
    np.testing.assert_array_equal(
        prior.sample(1, np.random.default_rng(1))[0], prior.sample(4, np.random.default_rng(1))[0]
    )
    with pytest.raises(ValueError, match="tau has 2 entries"):
        GaussianPrior([0.0, 0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match=r"thetas has shape \(2, 2\)"):
        prior.log_prob(np.zeros((2, 2)))


# ------------------------------------------- several updates per batch (§10.3.1.3)
def reference_schedule(prior, n_batches, k, updates, rng, learning_rate=0.1):
    """IW-PGPE-OB with every batch reused, written plainly with the public estimator: its
    score matrix, the log-density difference as weights, the step along the unscaled
    estimate (the arithmetic of ``pgpe(gradient="scores")``)."""
    prior = prior.copy()
    thetas, returns, log_q, params = [], [], [], [prior.params]
    for _ in range(n_batches):
        ep = ENV.rollout(POLICY, k, T, rng, param_sampler=prior.copy())
        thetas.append(ep.policy_params)
        returns.append(ep.returns(GAMMA))
        log_q.append(prior.log_prob(ep.policy_params))
        th, r, lq = (np.concatenate(x) for x in (thetas, returns, log_q))
        for _ in range(updates):
            g = pgpe_gradient(r, th, prior, "optimal", prior.log_prob(th) - lq).grad
            step = ascent_step(g, g, learning_rate)
            prior.params, _ = reset_nonpositive(prior.params + step, slice(1, 2))
            params.append(prior.params)
    return np.array(params)


@pytest.mark.parametrize("updates", [1, 4])
def test_schedule_equals_the_plain_reference(updates):
    """U = 1 is the usual driver; U > 1 re-weights every batch, the newest included."""
    prior = GaussianPrior([-1.4], 0.8)
    res = pgpe(ENV, POLICY, prior, n_iterations=3, n_episodes=4, horizon=T, gamma=GAMMA,
               learning_rate=0.1, reuse="all", updates_per_batch=updates,
               rng=np.random.default_rng(11))  # fmt: skip
    ref = reference_schedule(prior, 3, 4, updates, np.random.default_rng(11))
    assert res.params.shape == ref.shape == (3 * updates + 1, 2)
    np.testing.assert_allclose(res.params, ref, rtol=1e-10, atol=1e-12)


class CountingEnv:
    """The toy task, counting the real episodes the learner draws."""

    def __init__(self):
        self.episodes, self.calls = 0, 0

    def rollout(self, policy, n, horizon, rng, param_sampler=None):
        self.episodes += n
        self.calls += 1
        return ENV.rollout(policy, n, horizon, rng, param_sampler=param_sampler)


@pytest.mark.parametrize("k", [1, 2, 5, 10, 20])
def test_schedule_spends_exactly_the_budget(k):
    env = CountingEnv()
    res = pgpe(env, POLICY, TARGET, n_iterations=20 // k, n_episodes=k, horizon=T,
               gamma=GAMMA, learning_rate=0.1, reuse="all", updates_per_batch=7,
               rng=np.random.default_rng(k))  # fmt: skip
    assert env.episodes == 20 and env.calls == 20 // k
    rows = 7 * (20 // k)
    assert res.n_iterations == rows and res.params.shape == (rows + 1, 2)
    # Update j sees the batches 0 .. j // U: k more samples after every batch.
    np.testing.assert_array_equal(res.n_samples, k * (np.arange(rows) // 7 + 1))
    # Each batch's mean return is repeated on its U rows.
    assert np.all(res.returns.reshape(-1, 7) == res.returns[::7, None])


def test_newest_batch_weighs_one_only_before_its_first_step():
    kwargs = dict(n_iterations=4, n_episodes=6, horizon=T, gamma=GAMMA, learning_rate=0.2,
                  updates_per_batch=3, rng=np.random.default_rng(5))  # fmt: skip
    res = pgpe(ENV, POLICY, TARGET, **kwargs)  # reuse=None: the window is the newest batch
    first = np.arange(res.n_iterations) % 3 == 0
    assert np.all(res.max_log_weights[first] == 0.0)
    assert np.all(res.effective_sample_sizes[first] == 6.0)
    # After a step the prior has moved: the same batch is re-weighted (ESS < N).
    assert np.all(res.effective_sample_sizes[~first] < 6.0)
    assert np.all(res.max_log_weights[~first] != 0.0)
    niw = pgpe(ENV, POLICY, TARGET, importance=False, **kwargs)
    assert np.all(niw.effective_sample_sizes == 6.0) and np.all(niw.max_log_weights == 0.0)


def test_schedule_callback_rows_test_episodes_and_stop():
    kwargs = dict(n_iterations=3, n_episodes=4, horizon=T, gamma=GAMMA, learning_rate=0.1,
                  reuse="all", updates_per_batch=5)  # fmt: skip
    seen = []

    tested = []

    def record(step):
        seen.append((step.iteration, step.estimate.n_samples))
        tested.append(step.test_return)

    res = pgpe(ENV, POLICY, TARGET, rng=np.random.default_rng(2), test_episodes=3,
               callback=record, **kwargs)  # fmt: skip
    assert seen == [(j, 4 * (j // 5 + 1)) for j in range(15)]
    assert res.test_returns.shape == (16,)
    np.testing.assert_array_equal(tested, res.test_returns[1:])  # the update's own test
    env = CountingEnv()
    stopped = pgpe(env, POLICY, TARGET, rng=np.random.default_rng(2),
                   callback=lambda step: step.iteration == 6, **kwargs)  # fmt: skip
    # Stopping in the second batch's updates draws no third batch; learning is unchanged.
    assert stopped.n_iterations == 7 and env.episodes == 8
    np.testing.assert_array_equal(stopped.params, res.params[:8])


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "100", None])
def test_bad_updates_per_batch_raises(bad):
    with pytest.raises(ValueError, match=r"updates_per_batch must be a positive integer, got"):
        pgpe(ENV, POLICY, TARGET, n_iterations=2, n_episodes=2, horizon=3, gamma=GAMMA,
             learning_rate=0.1, rng=np.random.default_rng(0), updates_per_batch=bad)  # fmt: skip


def test_iw_pgpe_schedule_is_pgpe_with_the_schedule_settings():
    from statrl_drake.search.pgpe import iw_pgpe_schedule

    prior = GaussianPrior(np.array([-0.5]), np.array([1.0]))
    policy = DeterministicLinearPolicy(LinearStateFeatures(1), 1)
    common = dict(horizon=10, gamma=0.9, learning_rate=0.1)
    got = iw_pgpe_schedule(ENV, policy, prior, budget=6, batch_size=2, updates_per_batch=3,
                           rng=np.random.default_rng(1), **common)  # fmt: skip
    want = pgpe(ENV, policy, prior, n_iterations=3, n_episodes=2, reuse="all", importance=True,
                baseline="optimal", updates_per_batch=3, rng=np.random.default_rng(1),
                **common)  # fmt: skip
    np.testing.assert_array_equal(got.params, want.params)
    assert got.params.shape[0] == 3 * 3 + 1
    with pytest.raises(ValueError, match="does not divide"):
        iw_pgpe_schedule(ENV, policy, prior, budget=5, batch_size=2, rng=np.random.default_rng(0),
                         **common)  # fmt: skip


# ------------------------------------- gradient="scores": the per-sample estimator's arithmetic
@pytest.mark.parametrize(("n_batches", "k", "updates"), [(1, 20, 30), (3, 4, 5)])
def test_scores_gradient_is_the_per_sample_estimator_to_the_bit(n_batches, k, updates):
    """The fixed budget of §10.3.1.2 (one batch, many updates) and a schedule."""
    prior = GaussianPrior([-1.4], 0.8)
    res = pgpe(ENV, POLICY, prior, n_iterations=n_batches, n_episodes=k, horizon=T,
               gamma=GAMMA, learning_rate=0.1, reuse="all", updates_per_batch=updates,
               gradient="scores", rng=np.random.default_rng(4))  # fmt: skip
    ref = reference_schedule(prior, n_batches, k, updates, np.random.default_rng(4))
    np.testing.assert_array_equal(res.params, ref)
    assert res.params.shape == (n_batches * updates + 1, 2)


def test_scores_and_window_gradients_agree_to_rounding():
    kwargs = dict(n_iterations=4, n_episodes=5, horizon=T, gamma=GAMMA, learning_rate=0.1,
                  reuse=2, truncate=3.0, updates_per_batch=3)  # fmt: skip
    runs = {g: pgpe(ENV, POLICY, TARGET, gradient=g, rng=np.random.default_rng(9), **kwargs)
            for g in ("window", "scores")}  # fmt: skip
    window, scores = runs["window"], runs["scores"]
    np.testing.assert_allclose(scores.params, window.params, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(scores.gradient_norms, window.gradient_norms, rtol=1e-9)
    np.testing.assert_allclose(scores.max_log_weights, window.max_log_weights, atol=1e-12)
    np.testing.assert_array_equal(scores.n_samples, window.n_samples)
    with pytest.raises(ValueError, match=r"gradient must be one of \('window', 'scores'\)"):
        pgpe(ENV, POLICY, TARGET, gradient="exact", rng=np.random.default_rng(0), **kwargs)
