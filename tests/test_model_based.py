"""Model-based RL (ch. 10): continuous chain walk, ModelEnv, the Drake stochastic plant, M-PGPE."""

from __future__ import annotations

import math

import numpy as np
import pytest

from statrl_drake.data import Episodes
from statrl_drake.drake.model_plant import ModelPlant, simulate_open_loop
from statrl_drake.envs.continuous_chain import (
    CHAIN_POLICY_CENTERS,
    ContinuousChainWalk,
    six_gaussian_features,
    six_gaussian_policy,
)
from statrl_drake.model_based import (
    ModelEnv,
    UniformBoxPolicy,
    collect_transitions,
    m_pgpe,
)
from statrl_drake.policies import GaussianPrior

GAMMA = 0.99
T = 10


class LinearGaussianModel:
    """``s' = W^T [s, a, 1] + sigma * eps``: the density-estimator interface, by least squares.

    With ``W`` given it is a known model (no fit needed); ``fit`` estimates ``W`` and a
    per-output ``sigma``.
    """

    def __init__(self, weights: np.ndarray | None = None, sigma: float | np.ndarray = 1.0):
        self.weights_ = None if weights is None else np.asarray(weights, dtype=float)
        self.sigma_ = np.atleast_1d(np.asarray(sigma, dtype=float))

    @staticmethod
    def _design(X):
        X = np.asarray(X, dtype=float)
        return np.concatenate([X, np.ones((X.shape[0], 1))], axis=1)

    def fit(self, X, Y):
        Z, Y = self._design(X), np.asarray(Y, dtype=float)
        self.weights_ = np.linalg.lstsq(Z, Y, rcond=None)[0]
        self.sigma_ = np.std(Y - Z @ self.weights_, axis=0)
        return self

    def log_density(self, X, Y):
        z = (np.asarray(Y) - self._design(X) @ self.weights_) / self.sigma_
        return np.sum(-0.5 * z * z - np.log(self.sigma_) - 0.5 * math.log(2 * math.pi), axis=1)

    def sample(self, X, rng):
        mean = self._design(X) @ self.weights_
        return mean + self.sigma_ * rng.standard_normal(mean.shape)


def chain_truth_model() -> LinearGaussianModel:
    """The Gaussian chain's dynamics ``s' = s + a + 0.3 eps`` (before clipping)."""
    return LinearGaussianModel(np.array([[1.0], [1.0], [0.0]]), 0.3)


class OpenLoop:
    """A policy that plays a fixed ``(T, M, da)`` action sequence, ignoring the states."""

    stochastic = False

    def __init__(self, actions: np.ndarray) -> None:
        self.actions, self.t = actions, 0

    def sample(self, states, rng):
        a = self.actions[self.t]
        self.t += 1
        return a


def prior0() -> GaussianPrior:
    return GaussianPrior(np.zeros(6), 1.0)


# ------------------------------------------------------------ continuous chain
def test_chain_reward_is_the_open_interval_4_6():
    s = np.array([[3.99], [4.0], [4.01], [5.0], [5.99], [6.0], [9.0]])
    np.testing.assert_array_equal(ContinuousChainWalk.reward(None, None, s), [0, 0, 1, 1, 1, 0, 0])
    assert ContinuousChainWalk.reward(None, None, np.full((2, 3, 1), 5.0)).shape == (2, 3)


def test_chain_gaussian_step_moments_and_clipping():
    env = ContinuousChainWalk()
    rng = np.random.default_rng(0)
    nxt = env.step(np.full((40000, 1), 3.0), np.full((40000, 1), 2.0), rng)
    assert abs(nxt.mean() - 5.0) < 4 * 0.3 / 200
    assert abs(nxt.std() - 0.3) < 0.01
    # The action is pulled back to 5 and the state projected onto [0, 10].
    edge = env.step(np.array([[9.5], [0.2]]), np.array([[50.0], [-50.0]]), rng)
    np.testing.assert_array_equal(edge, [[10.0], [0.0]])
    quiet = ContinuousChainWalk(noise_std=0.0)
    np.testing.assert_allclose(quiet.step(np.array([[1.0]]), np.array([[9.0]]), rng), [[6.0]])


def test_chain_bimodal_step_has_two_equal_modes():
    env = ContinuousChainWalk("bimodal")
    nxt = env.step(np.full((20000, 1), 5.0), np.full((20000, 1), 3.0), np.random.default_rng(1))
    upper = nxt > 5.0
    assert abs(upper.mean() - 0.5) < 0.02  # se 0.0035
    assert abs(nxt[upper].mean() - 8.0) < 0.01 and abs(nxt[~upper].mean() - 2.0) < 0.01
    assert abs(nxt[upper].std() - 0.3) < 0.01


def test_chain_true_model_density_integrates_to_one_inside_the_box():
    for variant in ("gaussian", "bimodal"):
        model = ContinuousChainWalk(variant).true_model()
        y = np.linspace(-5, 15, 20001)[:, None]
        x = np.tile([[5.0, 2.0]], (y.shape[0], 1))
        mass = np.trapezoid(np.exp(model.log_density(x, y)), y[:, 0])
        assert abs(mass - 1.0) < 1e-6, variant


def test_chain_rollout_records_clipped_actions_and_rewards_of_next_states():
    env = ContinuousChainWalk()
    policy = six_gaussian_policy(np.full(6, 20.0))  # far outside the action box
    ep = env.rollout(policy, 50, T, np.random.default_rng(2), param_sampler=prior0())
    assert ep.states.shape == (50, T + 1, 1) and ep.policy_params.shape == (50, 6)
    assert ep.actions.min() >= -5 and ep.actions.max() <= 5
    assert ep.states.min() >= 0 and ep.states.max() <= 10
    np.testing.assert_array_equal(
        ep.rewards, ContinuousChainWalk.reward(None, None, ep.states[:, 1:])
    )
    # Start states are uniform on [0, 10].
    s0 = env.sample_initial_states(20000, np.random.default_rng(3))
    assert s0.min() >= 0 and s0.max() <= 10 and abs(s0.mean() - 5) < 0.06


def test_chain_rollout_is_deterministic_given_the_seed():
    env = ContinuousChainWalk("bimodal")
    policy = six_gaussian_policy()
    a = env.rollout(policy, 20, T, np.random.default_rng(7), param_sampler=prior0())
    b = env.rollout(policy, 20, T, np.random.default_rng(7), param_sampler=prior0())
    c = env.rollout(policy, 20, T, np.random.default_rng(8), param_sampler=prior0())
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.policy_params, b.policy_params)
    assert not np.array_equal(a.states, c.states)


def test_six_gaussian_policy_features():
    phi = six_gaussian_features()(np.array([[4.0]]))
    expected = np.exp(-((4.0 - np.array(CHAIN_POLICY_CENTERS)) ** 2) / 2)
    np.testing.assert_allclose(phi[0], expected)
    theta = np.arange(6.0)
    np.testing.assert_allclose(
        six_gaussian_policy(theta).sample(np.array([[4.0]])), [[expected @ theta]]
    )


def test_chain_bad_inputs():
    with pytest.raises(ValueError, match="variant"):
        ContinuousChainWalk("trimodal")
    with pytest.raises(ValueError, match="noise_std"):
        ContinuousChainWalk(noise_std=-1.0)
    env = ContinuousChainWalk()
    with pytest.raises(TypeError, match="rng"):
        env.rollout(six_gaussian_policy(), 2, T, 0)
    with pytest.raises(ValueError, match="initial_states"):
        env.rollout(six_gaussian_policy(), 2, T, np.random.default_rng(0), initial_states=[1.0])
    with pytest.raises(ValueError, match="X has shape"):
        env.true_model().sample(np.zeros((3, 3)), np.random.default_rng(0))


# ------------------------------------------------------------------- ModelEnv
def test_collect_transitions_pairs_each_state_action_with_its_successor():
    env = ContinuousChainWalk()
    ep = env.rollout(UniformBoxPolicy(-5, 5), 4, T, np.random.default_rng(0))
    X, Y = collect_transitions(ep)
    assert X.shape == (4 * T, 2) and Y.shape == (4 * T, 1)
    # time-major rows: row N*t + n is step t of episode n
    np.testing.assert_array_equal(X[4 * 3 + 2], [ep.states[2, 3, 0], ep.actions[2, 3, 0]])
    np.testing.assert_array_equal(Y[4 * 3 + 2], ep.states[2, 4])


def test_model_env_with_the_true_dynamics_matches_the_real_return_distribution():
    env = ContinuousChainWalk()
    sim = ModelEnv.like(env, chain_truth_model())
    policy = six_gaussian_policy()
    prior = GaussianPrior(np.array([2.0, 2.0, 0.5, -0.5, -2.0, -2.0]), 0.5)  # a decent policy
    n = 4000
    real = env.rollout(policy, n, T, np.random.default_rng(10), param_sampler=prior)
    fake = sim.rollout(policy, n, T, np.random.default_rng(11), param_sampler=prior)
    r_real, r_fake = real.returns(GAMMA), fake.returns(GAMMA)
    se = math.sqrt(r_real.var() / n + r_fake.var() / n)
    assert abs(r_real.mean() - r_fake.mean()) < 4 * se
    assert r_real.mean() > 3.0  # the comparison is not between two zero returns
    # More than the mean: each step's reward is Bernoulli, and every step's rate agrees.
    p_real, p_fake = real.rewards.mean(axis=0), fake.rewards.mean(axis=0)
    se_t = np.sqrt((p_real * (1 - p_real) + p_fake * (1 - p_fake)) / n) + 1e-12
    assert np.all(np.abs(p_real - p_fake) < 4 * se_t)


def test_model_env_is_deterministic_and_draws_in_the_documented_order():
    sim = ModelEnv.like(ContinuousChainWalk(), chain_truth_model())
    policy = six_gaussian_policy()
    a = sim.rollout(policy, 3000, T, np.random.default_rng(5), param_sampler=prior0())
    b = sim.rollout(policy, 3000, T, np.random.default_rng(5), param_sampler=prior0())
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.rewards, b.rewards)
    rng = np.random.default_rng(5)
    s0 = rng.uniform(0, 10, size=(3000, 1))
    np.testing.assert_array_equal(a.states[:, 0], s0)
    np.testing.assert_array_equal(a.policy_params, prior0().sample(3000, rng))


def test_model_env_fitted_gaussian_model_recovers_the_dynamics():
    env = ContinuousChainWalk()
    ep = env.rollout(UniformBoxPolicy(-5, 5), 200, T, np.random.default_rng(0))
    X, Y = collect_transitions(ep)
    inside = (Y[:, 0] > 0.5) & (Y[:, 0] < 9.5)  # away from the clipping
    model = LinearGaussianModel().fit(X[inside], Y[inside])
    np.testing.assert_allclose(model.weights_[:2, 0], [1.0, 1.0], atol=0.03)
    assert abs(model.sigma_[0] - 0.3) < 0.03


def test_model_env_reward_of_three_arguments_and_stochastic_policies():
    sim = ModelEnv(
        chain_truth_model(),
        lambda s, a, s_next: -np.abs(a[:, 0]),
        lambda n, rng: np.full((n, 1), 5.0),
        action_low=-1.0,
        action_high=1.0,
    )
    ep = sim.rollout(UniformBoxPolicy(-3, 3), 100, 4, np.random.default_rng(0))
    np.testing.assert_allclose(ep.rewards, -np.abs(ep.actions[:, :, 0]))
    assert np.abs(ep.actions).max() <= 1.0
    assert ep.logp_behavior is not None
    np.testing.assert_allclose(ep.logp_behavior, -math.log(6.0))


def test_model_env_bad_inputs():
    with pytest.raises(TypeError, match="model must have a sample"):
        ModelEnv(object(), ContinuousChainWalk.reward, ContinuousChainWalk().sample_initial_states)
    with pytest.raises(ValueError, match="action_low must be <= action_high"):
        ModelEnv(chain_truth_model(), np.zeros, np.zeros, action_low=1.0, action_high=-1.0)
    sim = ModelEnv.like(ContinuousChainWalk(), chain_truth_model())
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n_episodes"):
        sim.rollout(six_gaussian_policy(), 0, T, rng)
    with pytest.raises(ValueError, match="initial_states"):
        sim.rollout(six_gaussian_policy(), 3, T, rng, initial_states=np.zeros((2, 1)))
    with pytest.raises(TypeError, match="sample_with_params"):
        sim.rollout(UniformBoxPolicy(-1, 1), 3, T, rng, param_sampler=prior0())
    broken = ModelEnv(
        LinearGaussianModel(np.zeros((3, 2)), 1.0),  # draws (n, 2) for ds = 1
        ContinuousChainWalk.reward,
        ContinuousChainWalk().sample_initial_states,
    )
    with pytest.raises(ValueError, match="model.sample returned shape"):
        broken.rollout(six_gaussian_policy(), 3, T, rng)
    with pytest.raises(TypeError, match="Episodes"):
        collect_transitions((np.zeros(3), np.zeros(3)))


# ---------------------------------------------------------------- Drake plant
def _open_loop_case(sim: ModelEnv, m: int, ds: int, da: int, seed: int):
    rng = np.random.default_rng(100 + seed)
    s0 = rng.uniform(0, 10, (m, ds))
    actions = rng.uniform(-7, 7, (T, m, da))
    ep = sim.rollout(OpenLoop(actions), m, T, np.random.default_rng(seed), initial_states=s0)
    plant = ModelPlant(sim, m, ds, da, period=0.1)
    return ep, simulate_open_loop(plant, s0, actions, seed)


@pytest.mark.parametrize("variant", ["gaussian", "bimodal"])
def test_model_plant_equals_model_env_for_the_same_seed(variant):
    env = ContinuousChainWalk(variant)
    ep, states = _open_loop_case(ModelEnv.like(env, env.true_model()), 64, 1, 1, seed=3)
    np.testing.assert_array_equal(states, ep.states)
    assert not np.all(states[:, 1:] == states[:, :1])  # it really moved


def test_model_plant_multidimensional_batch_layout():
    # ds = 2, da = 2: a mixing linear model, so a row-major layout mistake would show.
    w = np.array([[1.0, 0.1], [0.2, 0.9], [0.5, 0.0], [0.0, -0.5], [0.1, 0.2]])
    sim = ModelEnv(LinearGaussianModel(w, [0.1, 0.2]), lambda s, a, s2: s2[:, 0], lambda n, r: None)
    ep, states = _open_loop_case(sim, 7, 2, 2, seed=4)
    np.testing.assert_array_equal(states, ep.states)


def test_model_plant_reseed_repeats_and_bad_inputs():
    env = ContinuousChainWalk()
    sim = ModelEnv.like(env, env.true_model())
    plant = ModelPlant(sim, 5, 1, 1)
    s0, actions = np.full((5, 1), 5.0), np.ones((T, 5, 1))
    first = simulate_open_loop(plant, s0, actions, seed=9)
    np.testing.assert_array_equal(first, simulate_open_loop(plant, s0, actions, seed=9))
    assert not np.array_equal(first, simulate_open_loop(plant, s0, actions, seed=10))
    with pytest.raises(TypeError, match="ModelEnv"):
        ModelPlant(env.true_model(), 5, 1, 1)
    with pytest.raises(ValueError, match="batch_size"):
        ModelPlant(sim, 0, 1, 1)
    with pytest.raises(ValueError, match="period"):
        ModelPlant(sim, 5, 1, 1, period=0.0)
    with pytest.raises(ValueError, match="states has shape"):
        plant.set_states(plant.CreateDefaultContext(), np.zeros((4, 1)))
    with pytest.raises(ValueError, match="actions has shape"):
        simulate_open_loop(plant, s0, np.ones((T, 4, 1)), seed=0)


# --------------------------------------------------------------------- M-PGPE
def _m_pgpe(model, variant="gaussian", **kw):
    settings = dict(
        budget_episodes=20,
        n_iterations=25,
        horizon=T,
        gamma=GAMMA,
        learning_rate=0.3,
        rng=np.random.default_rng(0),
        test_episodes=200,
    )
    settings.update(kw)
    env = ContinuousChainWalk(variant)
    return m_pgpe(env, model, six_gaussian_policy(), prior0(), **settings)


def test_m_pgpe_with_the_oracle_model_improves_the_real_return():
    result = _m_pgpe(ContinuousChainWalk().true_model())
    test = result.test_returns
    assert test.shape == (26,) and result.search.params.shape == (26, 12)
    assert test[-1] > test[0] + 4.0, test  # from ~1.7 to above 7 (the maximum is ~9.9)
    assert result.real_episodes.n_episodes == 20
    assert np.all(result.search.n_samples == 1000)


def test_m_pgpe_with_a_fitted_model_improves_and_is_reproducible():
    result = _m_pgpe(LinearGaussianModel(), n_iterations=15, n_artificial=300, n_baseline=300)
    again = _m_pgpe(LinearGaussianModel(), n_iterations=15, n_artificial=300, n_baseline=300)
    np.testing.assert_array_equal(result.search.params, again.search.params)
    assert result.test_returns[-1] > result.test_returns[0] + 2.0
    # The random budget: uniform actions over [-5, 5], no policy parameters.
    real = result.real_episodes
    assert isinstance(real, Episodes) and real.policy_params is None
    assert real.actions.min() >= -5 and real.actions.max() <= 5


def test_m_pgpe_fits_a_clone_and_leaves_the_callers_model_alone():
    model = LinearGaussianModel()
    result = _m_pgpe(model, n_iterations=2, n_artificial=50, n_baseline=50, test_episodes=0)
    assert model.weights_ is None and np.array_equal(model.sigma_, [1.0])  # never fitted
    assert result.model is not model and result.model.weights_ is not None
    # The clone is fitted to the returned budget exactly as the caller's model would be.
    expected = LinearGaussianModel().fit(*collect_transitions(result.real_episodes))
    np.testing.assert_array_equal(result.model.weights_, expected.weights_)


def test_m_pgpe_callback_sees_each_update_and_can_stop():
    seen = []

    def stop_after_three(step):
        seen.append((step.iteration, step.test_return, step.current.params.copy()))
        return step.iteration == 2

    result = _m_pgpe(LinearGaussianModel(), n_iterations=10, n_artificial=50, n_baseline=50,
                     test_episodes=5, test_every=2, callback=stop_after_three)  # fmt: skip
    assert [k for k, _, _ in seen] == [0, 1, 2] and result.search.n_iterations == 3
    assert seen[0][1] is None and seen[1][1] == result.test_returns[1]  # update 2 was tested
    np.testing.assert_array_equal(seen[2][2], result.search.final_params)
    np.testing.assert_array_equal(result.test_iterations, [0, 2])


def test_m_pgpe_policy_collection_uses_the_initial_prior():
    result = _m_pgpe(LinearGaussianModel(), collection="policy", n_iterations=2, test_episodes=0)
    assert result.real_episodes.policy_params.shape == (20, 6)
    assert result.test_returns is None


def test_m_pgpe_bad_inputs():
    oracle = ContinuousChainWalk().true_model()
    with pytest.raises(ValueError, match="collection"):
        _m_pgpe(oracle, collection="greedy")
    with pytest.raises(ValueError, match="budget_episodes"):
        _m_pgpe(oracle, budget_episodes=0)
    with pytest.raises(ValueError, match="n_baseline"):
        _m_pgpe(oracle, n_baseline=-3)
    with pytest.raises(TypeError, match="fit"):
        _m_pgpe(object())
    with pytest.raises(TypeError, match="prior"):
        m_pgpe(
            ContinuousChainWalk(), oracle, six_gaussian_policy(), np.zeros(12),
            budget_episodes=2, n_iterations=1, horizon=T, gamma=GAMMA, learning_rate=0.1,
            rng=np.random.default_rng(0),
        )  # fmt: skip
    with pytest.raises(ValueError, match="parameters"):
        m_pgpe(
            ContinuousChainWalk(), oracle, six_gaussian_policy(), GaussianPrior(np.zeros(3)),
            budget_episodes=2, n_iterations=1, horizon=T, gamma=GAMMA, learning_rate=0.1,
            rng=np.random.default_rng(0),
        )  # fmt: skip


# ------------------------------------------------------- with the real estimator
def test_lscde_model_env_and_plant_agree_and_m_pgpe_runs():
    density = pytest.importorskip("statrl_drake.density")
    env = ContinuousChainWalk("bimodal")
    real = env.rollout(UniformBoxPolicy(-5, 5), 20, T, np.random.default_rng(0))
    model = density.LSCDE(n_centers=50, sigma=0.3, lam=0.1, random_state=0)
    model.fit(*collect_transitions(real))
    sim = ModelEnv.like(env, model)
    ep, states = _open_loop_case(sim, 32, 1, 1, seed=5)
    np.testing.assert_array_equal(states, ep.states)
    assert states.min() >= 0 and states.max() <= 10  # the state box holds for a learned model
    result = _m_pgpe(model, "bimodal", n_iterations=2, n_artificial=100, n_baseline=100)
    assert np.all(np.isfinite(result.test_returns))
