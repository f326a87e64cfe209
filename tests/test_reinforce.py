"""REINFORCE, natural gradients and their drivers against the exact LQ task (§7.2-7.3)."""

import warnings

import numpy as np
import pytest

from statrl_drake import importance as iw
from statrl_drake.envs.lq import LinearQuadraticTask, natural_gradient_lq, peer_benchmark_lq
from statrl_drake.envs.toy import LinearStateFeatures
from statrl_drake.policies import DeterministicLinearPolicy, GaussianLinearPolicy, GaussianPrior
from statrl_drake.search import (
    ascent_step,
    fisher_information,
    natural_gradient,
    optimal_baseline,
    reinforce,
    reinforce_gradient,
    reset_nonpositive,
)
from statrl_drake.value.solvers import IllConditionedWarning

GAMMA = 0.95
T = 5


def _policy(mu=-0.5, sigma=0.5) -> GaussianLinearPolicy:
    return GaussianLinearPolicy(LinearStateFeatures(), mu=np.array([[mu]]), sigma=sigma)


def _within(estimate, se, exact, k=4.0):
    assert np.all(np.abs(estimate - exact) <= k * se), (estimate, exact, se)


@pytest.fixture(scope="module")
def task():
    return natural_gradient_lq()


@pytest.fixture(scope="module")
def on_policy(task):
    return task.rollout(_policy(), 40_000, T, np.random.default_rng(0))


# ------------------------------------------------------------------ the LQ task
def test_riccati_gains_are_the_book_and_issue_optima(task):
    assert task.riccati_gain() == pytest.approx(-0.912, abs=5e-4)
    assert peer_benchmark_lq().riccati_gain() == pytest.approx(-0.899, abs=5e-4)
    # The best stationary gain of the finite-horizon deterministic task is the same.
    for t in (5, 20):
        w = np.linspace(-0.95, -0.87, 8001)
        best = w[np.argmax(task.expected_return(w, 0.0, t))]
        assert best == pytest.approx(task.riccati_gain(), abs=2e-5)
    peer = peer_benchmark_lq()
    w = np.linspace(-0.95, -0.85, 10001)
    assert w[np.argmax(peer.expected_return(w, 0.0, 20))] == pytest.approx(
        peer.riccati_gain(), abs=2e-5
    )


def test_exact_return_gradient_and_fisher(task, on_policy):
    mu, sigma, h = -0.5, 0.5, 1e-6
    grad = task.expected_return_gradient(mu, sigma, T)
    fd = [
        (task.expected_return(mu + h, sigma, T) - task.expected_return(mu - h, sigma, T)) / 2 / h,
        (task.expected_return(mu, sigma + h, T) - task.expected_return(mu, sigma - h, T)) / 2 / h,
    ]
    np.testing.assert_allclose(grad, fd, rtol=1e-6)
    r = on_policy.returns(GAMMA)
    _within(r.mean(), r.std() / np.sqrt(r.size), task.expected_return(mu, sigma, T))
    # The book's trajectory Fisher estimator averages to the exact F.
    f_hat = fisher_information(on_policy, _policy())
    exact = task.fisher_information(mu, sigma, T)
    np.testing.assert_allclose(f_hat, exact, rtol=0.05, atol=0.05 * exact[1, 1])
    np.testing.assert_allclose(
        fisher_information(on_policy, _policy(), estimator="per_step"), exact, rtol=0.05, atol=0.2
    )


def test_exact_prior_return_matches_monte_carlo():
    peer = peer_benchmark_lq()
    prior = GaussianPrior(np.array([-0.7]), 0.1)
    policy = DeterministicLinearPolicy(LinearStateFeatures())
    ep = peer.rollout(policy, 20_000, 20, np.random.default_rng(1), param_sampler=prior)
    r = ep.returns(0.9)
    _within(r.mean(), r.std() / np.sqrt(r.size), peer.expected_return_prior(-0.7, 0.1, 20))
    np.testing.assert_allclose(ep.states[:, 0, 0], 10.0)
    assert ep.logp_behavior is None and ep.policy_params.shape == (20_000, 1)
    h = 1e-6
    fd = (
        (
            peer.expected_return_prior(-0.7 + h, 0.1, 20)
            - peer.expected_return_prior(-0.7 - h, 0.1, 20)
        )
        / 2
        / h
    )
    assert peer.prior_gradient(-0.7, 0.1, 20)[0] == pytest.approx(fd, rel=1e-5)


def test_rollout_is_deterministic_per_seed_and_checks_inputs(task):
    a = task.rollout(_policy(), 7, 4, np.random.default_rng(5))
    b = task.rollout(_policy(), 7, 4, np.random.default_rng(5))
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.logp_behavior, b.logp_behavior)
    np.testing.assert_array_equal(a.states[:, 1:, 0], a.states[:, :-1, 0] + a.actions[:, :, 0])
    np.testing.assert_allclose(
        a.rewards, -(0.5 * a.states[:, :-1, 0] ** 2 + 0.05 * a.actions[:, :, 0] ** 2)
    )
    with pytest.raises(ValueError, match="n_episodes must be a positive integer"):
        task.rollout(_policy(), 0, 4, np.random.default_rng(0))
    with pytest.raises(TypeError, match="rng must be a numpy Generator"):
        task.rollout(_policy(), 3, 4, 0)
    with pytest.raises(ValueError, match=r"initial_states has shape \(2,\), expected \(3,\)"):
        task.rollout(_policy(), 3, 4, np.random.default_rng(0), initial_states=np.zeros(2))
    with pytest.raises(TypeError, match="sample_with_params"):
        task.rollout(_policy(), 3, 4, np.random.default_rng(0), param_sampler=lambda n, r: None)
    with pytest.raises(ValueError, match="gamma must be in"):
        LinearQuadraticTask(gamma=0.0)


# ------------------------------------------------------------------- estimators
def test_reinforce_is_unbiased(task, on_policy):
    exact = task.expected_return_gradient(-0.5, 0.5, T)
    n = on_policy.n_episodes
    for baseline in ("none", -2.0):  # any constant baseline keeps the estimator unbiased
        est = reinforce_gradient(on_policy, _policy(), GAMMA, baseline=baseline)
        se = est.per_episode.std(axis=0) / np.sqrt(n)
        _within(est.grad, se, exact)
        np.testing.assert_allclose(est.grad, est.per_episode.mean(axis=0))
    # The optimal baseline estimated from the same samples is consistent (bias O(1/N)).
    est = reinforce_gradient(on_policy, _policy(), GAMMA, baseline="optimal")
    _within(est.grad, est.per_episode.std(axis=0) / np.sqrt(n), exact)


def test_optimal_baseline_formula_and_variance_reduction(task, on_policy):
    policy = _policy()
    est = reinforce_gradient(on_policy, policy, GAMMA, baseline="optimal")
    r = on_policy.returns(GAMMA)
    g = est.per_episode / (r - est.baseline)[:, None]  # recover sum_t grad log pi
    sq = np.sum(g * g, axis=1)
    assert est.baseline == pytest.approx(np.sum(r * sq) / np.sum(sq))
    # Variance of the estimate across 800 independent runs of N = 50 episodes each.
    runs = [on_policy[i * 50 : (i + 1) * 50] for i in range(800)]
    trace_var = {
        b: np.var(
            [reinforce_gradient(ep, policy, GAMMA, baseline=b).grad for ep in runs], axis=0
        ).sum()
        for b in ("none", "optimal")
    }
    assert trace_var["optimal"] < 0.6 * trace_var["none"]


def test_importance_weights_are_one_on_policy(on_policy):
    log_w = iw.log_episode_weights(
        iw.target_log_probs(_policy(), on_policy), on_policy.logp_behavior
    )
    assert np.all(log_w == 0.0)
    plain = reinforce_gradient(on_policy, _policy(), GAMMA, "optimal")
    weighted = reinforce_gradient(on_policy, _policy(), GAMMA, "optimal", log_weights=log_w)
    np.testing.assert_array_equal(plain.grad, weighted.grad)
    assert weighted.effective_sample_size == pytest.approx(on_policy.n_episodes)


def test_importance_weighted_reinforce_is_unbiased_off_policy(task):
    behaviour = _policy(mu=-0.3, sigma=0.7)
    target = _policy(mu=-0.5, sigma=0.5)
    ep = task.rollout(behaviour, 40_000, T, np.random.default_rng(2))
    log_w = iw.log_episode_weights(iw.target_log_probs(target, ep), ep.logp_behavior)
    exact = task.expected_return_gradient(-0.5, 0.5, T)
    for baseline in ("none", -2.0):
        est = reinforce_gradient(ep, target, GAMMA, baseline, log_weights=log_w)
        _within(est.grad, est.per_episode.std(axis=0) / np.sqrt(ep.n_episodes), exact)
    # Without the weights, the behaviour's samples estimate the wrong gradient.
    naive = reinforce_gradient(ep, target, GAMMA, "none")
    se = naive.per_episode.std(axis=0) / np.sqrt(ep.n_episodes)
    assert np.any(np.abs(naive.grad - exact) > 6 * se)
    # The IW optimal baseline is E[w^2 R ||g||^2] / E[w^2 ||g||^2].
    w = iw.weights(log_w)
    ob = reinforce_gradient(ep, target, GAMMA, "optimal", log_weights=log_w)
    g = ob.per_episode / (w * (ep.returns(GAMMA) - ob.baseline))[:, None]
    assert ob.baseline == pytest.approx(optimal_baseline(ep.returns(GAMMA), g, w))


def test_reinforce_handles_extreme_log_weights(on_policy):
    small = on_policy[:20]
    log_w = np.full(20, -800.0)
    log_w[3] = -799.0
    est = reinforce_gradient(small, _policy(), GAMMA, "optimal", log_weights=log_w)
    assert np.all(np.isfinite(est.grad)) and np.isfinite(est.baseline)
    with pytest.raises(ValueError, match="overflows"):
        reinforce_gradient(small, _policy(), GAMMA, "none", log_weights=np.full(20, 800.0))


def test_natural_gradient_is_the_fisher_solve(on_policy):
    ep = on_policy[:500]
    nat = natural_gradient(ep, _policy(), GAMMA, "optimal")
    vanilla = reinforce_gradient(ep, _policy(), GAMMA, "optimal")
    np.testing.assert_allclose(nat.vanilla, vanilla.grad)
    np.testing.assert_allclose(
        nat.grad, np.linalg.solve(fisher_information(ep, _policy()), vanilla.grad)
    )
    ridge = natural_gradient(ep, _policy(), GAMMA, "optimal", lam=0.5)
    np.testing.assert_allclose(
        ridge.grad, np.linalg.solve(nat.fisher + 0.5 * np.eye(2), vanilla.grad)
    )


class _Reparameterised:
    """A Gaussian policy in parameters phi with (mu, sigma) = (a phi_0 + b phi_1, exp(phi_1))."""

    def __init__(self, phi, a=2.0, b=0.3):
        self.a, self.b, self.n_params = a, b, 2
        self.params = np.asarray(phi, dtype=float)

    def theta(self):
        return np.array([self.a * self.params[0] + self.b * self.params[1], np.exp(self.params[1])])

    def jacobian(self):  # d theta / d phi
        return np.array([[self.a, self.b], [0.0, np.exp(self.params[1])]])

    def _base(self):
        return _policy(*self.theta())

    def log_prob(self, states, actions):
        return self._base().log_prob(states, actions)

    def grad_log_prob(self, states, actions):
        return self._base().grad_log_prob(states, actions) @ self.jacobian()


def test_natural_gradient_is_invariant_to_reparameterisation(on_policy):
    ep = on_policy[:300]
    theta = np.array([-0.5, 0.5])
    phi = np.array([(theta[0] - 0.3 * np.log(0.5)) / 2.0, np.log(0.5)])
    other = _Reparameterised(phi)
    np.testing.assert_allclose(other.theta(), theta)
    jac = other.jacobian()
    # A constant baseline keeps the invariance; the optimal one does not, exactly: its
    # ||g||^2 is a Euclidean norm in the parameter space.
    for fisher, baseline in [("trajectory", "none"), ("per_step", -2.0), ("trajectory", -1.0)]:
        nat_theta = natural_gradient(ep, _policy(), GAMMA, baseline, fisher=fisher).grad
        nat_phi = natural_gradient(ep, other, GAMMA, baseline, fisher=fisher).grad
        # The parameter change it induces, d theta = J d phi, is the same.
        np.testing.assert_allclose(jac @ nat_phi, nat_theta, rtol=1e-8)
    vanilla_phi = reinforce_gradient(ep, other, GAMMA).grad
    vanilla_theta = reinforce_gradient(ep, _policy(), GAMMA).grad
    assert not np.allclose(jac @ vanilla_phi, vanilla_theta, rtol=1e-2)


def test_singular_fisher_warns_instead_of_failing(on_policy):
    with pytest.warns(IllConditionedWarning, match="Fisher information matrix"):
        est = natural_gradient(on_policy[:1], _policy(), GAMMA, "none")
    assert np.all(np.isfinite(est.grad)) and est.jitter > 0


def test_step_rules():
    g = np.array([3.0, 4.0])
    np.testing.assert_allclose(ascent_step(g, g, 0.1, "plain"), 0.1 * g)
    np.testing.assert_allclose(np.linalg.norm(ascent_step(g, g, 0.1)), 0.1)
    f = np.array([[2.0, 0.5], [0.5, 1.0]])
    d = np.linalg.solve(f, g)
    step = ascent_step(d, g, 0.1)
    assert step @ f @ step == pytest.approx(0.01)
    np.testing.assert_array_equal(ascent_step(np.zeros(2), np.zeros(2), 0.1), 0.0)
    p, n = reset_nonpositive(np.array([1.0, -0.2]), [-1])
    np.testing.assert_array_equal(p, [1.0, 0.05])
    assert n == 1
    with pytest.raises(ValueError, match="step must be one of"):
        ascent_step(g, g, 0.1, "adam")


# --------------------------------------------------------------------- drivers
def _run(task, policy=None, **kw):
    settings = dict(
        n_iterations=30,
        n_episodes=20,
        horizon=10,
        gamma=GAMMA,
        learning_rate=0.1,
        rng=np.random.default_rng(3),
    )
    settings.update(kw)
    return reinforce(task, _policy(-0.1, 1.0) if policy is None else policy, **settings)


@pytest.mark.parametrize(
    "options",
    [
        dict(),
        dict(baseline="none", learning_rate=0.05),
        dict(natural=True, learning_rate=0.3),
        dict(natural=True, fisher="per_step", learning_rate=0.3),
        dict(reuse=3, truncate=2.0),
        dict(reuse="all", natural=True, learning_rate=0.3),
    ],
)
def test_drivers_improve_the_expected_return(task, options):
    result = _run(task, **options)
    start = task.expected_return(-0.1, 1.0, 10)
    end = task.expected_return(*result.final_params, 10)
    assert end > start + 0.5 * (task.expected_return(task.riccati_gain(), 0.0, 10) - start)
    assert result.params.shape == (31, 2) and result.returns.shape == (30,)
    assert np.all(result.params[:, 1] > 0)


@pytest.mark.parametrize("natural", [False, True])
def test_normalized_steps_have_length_eps_in_their_metric_with_reuse(task, natural):
    kw = dict(n_episodes=15, horizon=6, gamma=GAMMA, learning_rate=0.1, natural=natural)
    result = reinforce(task, _policy(), n_iterations=2, reuse=2, rng=np.random.default_rng(7), **kw)
    # Replay the driver's draws to rebuild the window of the second update.
    rng = np.random.default_rng(7)
    first = task.rollout(_policy(*result.params[0]), 15, 6, rng)
    second = task.rollout(_policy(*result.params[1]), 15, 6, rng)
    window = first.concatenate([first, second])
    target = _policy(*result.params[1])
    log_w = iw.log_episode_weights(iw.target_log_probs(target, window), window.logp_behavior)
    log_w[15:] = 0.0
    assert result.max_log_weights[1] == pytest.approx(log_w.max()) and log_w.max() > 0
    step = result.params[2] - result.params[1]
    metric = fisher_information(window, target, log_weights=log_w) if natural else np.eye(2)
    assert step @ metric @ step == pytest.approx(0.1**2, rel=1e-9)


def test_driver_is_deterministic_and_test_episodes_do_not_change_learning(task):
    a = _run(task, reuse=2, n_iterations=5)
    b = _run(task, reuse=2, n_iterations=5, test_episodes=10)
    np.testing.assert_array_equal(a.params, b.params)
    np.testing.assert_array_equal(a.returns, b.returns)
    c = _run(task, reuse=2, n_iterations=5, test_episodes=10)
    np.testing.assert_array_equal(b.test_returns, c.test_returns)
    assert b.test_returns.shape == (6,) and a.test_returns is None
    d = _run(task, reuse=2, n_iterations=5, rng=np.random.default_rng(4))
    assert not np.array_equal(a.params, d.params)
    assert list(a.n_samples) == [20, 40, 40, 40, 40]
    assert a.to_dict()["params"] == a.params.tolist()


def test_driver_resets_a_negative_sigma_and_stops_on_callback(task):
    seen = []

    def stop_after_two(step):
        seen.append((step.iteration, step.current.sigma, step.estimate.baseline))
        return step.iteration == 1

    result = _run(task, step="plain", learning_rate=5.0, callback=stop_after_two)
    assert result.n_iterations == 2 and len(seen) == 2
    assert result.resets.sum() >= 1 and np.all(result.params[:, 1] > 0)
    assert 0.05 in result.params[:, 1]


def test_driver_does_not_modify_the_policy(task):
    policy = _policy(-0.1, 1.0)
    _run(task, policy, n_iterations=2, n_episodes=5, horizon=4, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(policy.params, [-0.1, 1.0])


def test_bad_inputs_raise_clear_errors(task, on_policy):
    ep = on_policy[:10]
    with pytest.raises(ValueError, match="baseline must be one of"):
        reinforce_gradient(ep, _policy(), GAMMA, baseline="mean")
    with pytest.raises(ValueError, match=r"log_weights has shape \(3,\), expected \(10,\)"):
        reinforce_gradient(ep, _policy(), GAMMA, log_weights=np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        reinforce_gradient(ep, _policy(), GAMMA, log_weights=np.full(10, np.nan))
    with pytest.raises(TypeError, match="no grad_log_prob"):
        reinforce_gradient(ep, object(), GAMMA)
    with pytest.raises(TypeError, match="Episodes"):
        reinforce_gradient(ep.states, _policy(), GAMMA)
    with pytest.raises(ValueError, match="fisher estimator must be one of"):
        natural_gradient(ep, _policy(), GAMMA, fisher="empirical")
    with pytest.raises(ValueError, match="lam must be"):
        natural_gradient(ep, _policy(), GAMMA, lam=-1.0)
    for kw, message in [
        (dict(reuse="some"), "reuse must be"),
        (dict(reuse=0), "reuse must be"),
        (dict(learning_rate=0.0), "learning_rate must be"),
        (dict(truncate=2.0), "truncate needs importance"),
        (dict(step="adam"), "step must be one of"),
        (dict(natural=True, fisher="x"), "fisher estimator"),
        (dict(n_iterations=0), "n_iterations must be a positive integer"),
        (dict(test_episodes=-1), "test_episodes"),
    ]:
        if "truncate" in kw:
            kw = dict(kw, reuse=2, importance=False)
        with pytest.raises(ValueError, match=message):
            _run(task, **kw)
    with pytest.raises(TypeError, match="numpy Generator"):
        _run(task, rng=1)

    class NoDensityEnv:
        def rollout(self, policy, n, horizon, rng):
            return task.rollout(policy, n, horizon, rng).replace(logp_behavior=None)

    with pytest.raises(ValueError, match="needs env.rollout to fill logp_behavior"):
        _run(NoDensityEnv(), reuse=2)


def test_no_warnings_on_a_normal_run(task):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _run(task, natural=True, n_iterations=5, learning_rate=0.3)
