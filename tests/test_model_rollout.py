"""The Drake path of M-PGPE: a learned model as a stochastic plant in a loop with a batched
policy system (statrl_drake.drake.model_rollout) equals ModelEnv's numpy rollouts per seed."""

from __future__ import annotations

import numpy as np
import pytest

from statrl_drake.density import LSCDE, EpsNeighbourKDE, GaussianProcessModel
from statrl_drake.drake.model_rollout import BatchedPolicySystem, ModelDiagram
from statrl_drake.envs.continuous_chain import ContinuousChainWalk, six_gaussian_policy
from statrl_drake.features.base import LinearStateFeatures
from statrl_drake.model_based import ModelEnv, UniformBoxPolicy, collect_transitions, m_pgpe
from statrl_drake.policies import DeterministicLinearPolicy, GaussianLinearPolicy, GaussianPrior
from statrl_drake.reduction import ReducedDensity, SCEReducer

T = 10
FIELDS = ("states", "actions", "rewards", "policy_params", "logp_behavior")


def assert_same_episodes(a, b) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=name)


def chain_model_env(model) -> ModelEnv:
    env = ContinuousChainWalk("bimodal")
    real = env.rollout(UniformBoxPolicy(-5, 5), 20, T, np.random.default_rng(0))
    return ModelEnv.like(env, model.fit(*collect_transitions(real)))


CHAIN_MODELS = {
    "lscde": lambda: LSCDE(n_centers=50, sigma=0.3, lam=0.1, random_state=0),
    "eps_kde": lambda: EpsNeighbourKDE(eps=0.3, h=0.2),
    "gp": lambda: GaussianProcessModel(optimize=False, length_scale=0.5, noise_variance=0.05),
}


@pytest.mark.parametrize("name", sorted(CHAIN_MODELS))
def test_closed_loop_pgpe_rollout_equals_model_env(name):
    sim = chain_model_env(CHAIN_MODELS[name]())
    diagram = ModelDiagram(sim, period=0.1)
    policy, prior = six_gaussian_policy(), GaussianPrior(np.zeros(6), 1.0)
    for seed in (0, 1):
        want = sim.rollout(policy, 40, T, np.random.default_rng(seed), param_sampler=prior)
        got = diagram.rollout(policy, 40, T, np.random.default_rng(seed), param_sampler=prior)
        assert_same_episodes(want, got)
    assert got.actions.min() >= -5 and got.actions.max() <= 5  # recorded clipped
    assert np.ptp(got.states[:, 1:] - got.states[:, :-1]) > 1.0  # the states really moved
    # One diagram served both batches; it ran T periods; the draws sit in its parameter.
    loop = diagram.loop(40, 1, 1, 6)
    assert len(diagram._loops) == 1
    context = loop.simulator.get_context()
    assert context.get_time() == pytest.approx(T * 0.1)
    theta = loop.policy_system.GetMyContextFromRoot(context).get_numeric_parameter(0)
    np.testing.assert_array_equal(theta.get_value(), got.policy_params.ravel())


def test_closed_loop_stochastic_and_unparameterised_policies():
    # No param_sampler: the policy's update draws the actions from the rollout's Generator
    # before the plant's draw of the same instant; logp_behavior comes from the logs.
    sim = chain_model_env(CHAIN_MODELS["lscde"]())
    diagram = ModelDiagram(sim)
    features = six_gaussian_policy().features
    gaussian = GaussianLinearPolicy(features, 1, mu=np.linspace(-3, 3, 6), sigma=3.0)
    deterministic = six_gaussian_policy(np.linspace(2, -2, 6))
    for policy in (gaussian, deterministic):
        want = sim.rollout(policy, 30, T, np.random.default_rng(7))
        got = diagram.rollout(policy, 30, T, np.random.default_rng(7))
        assert_same_episodes(want, got)
    assert got.logp_behavior is None
    want = sim.rollout(gaussian, 30, T, np.random.default_rng(7))
    assert want.logp_behavior is not None and np.any(np.abs(want.actions) == 5.0)  # clipped
    # Same start states given explicitly.
    s0 = np.linspace(0, 10, 30)
    want = sim.rollout(gaussian, 30, T, np.random.default_rng(8), initial_states=s0)
    assert_same_episodes(
        want, diagram.rollout(gaussian, 30, T, np.random.default_rng(8), initial_states=s0)
    )


def _linear_2d_data(rng, n=300):
    """``s' = s + 0.5 [a1 + a2, a1 - a2] + noise``: ``s'`` depends on 4 inputs through 3
    directions (s1 + (a1 + a2) / 2, s2 + (a1 - a2) / 2 and the noise), ds = da = 2."""
    s = rng.uniform(-1, 1, (n, 2))
    a = rng.uniform(-1, 1, (n, 2))
    nxt = s + 0.5 * np.c_[a[:, 0] + a[:, 1], a[:, 0] - a[:, 1]] + 0.05 * rng.standard_normal((n, 2))
    return np.c_[s, a], nxt


def test_closed_loop_with_an_sce_reduced_model_in_two_dimensions():
    X, Y = _linear_2d_data(np.random.default_rng(0))
    fast = dict(n_restarts=1, n_centers=60, sigma_factors=[0.1, 0.3, 1.0], lams=[0.01, 0.1])
    model = ReducedDensity(
        SCEReducer(n_components=2, random_state=0, max_iter=10, **fast),
        LSCDE(n_centers=60, sigma=0.3, lam=0.1, random_state=0),
    ).fit(X, Y)
    assert model.n_components_ == 2
    sim = ModelEnv(
        model,
        lambda s, a, s_next: -np.sum(s_next**2, axis=1),
        lambda n, rng: rng.uniform(-1, 1, (n, 2)),
        action_low=-1.0,
        action_high=1.0,
        state_low=-1.5,
        state_high=1.5,
    )
    policy = DeterministicLinearPolicy(LinearStateFeatures(2), action_dim=2)
    prior = GaussianPrior(np.zeros(4), 0.5)
    want = sim.rollout(policy, 25, T, np.random.default_rng(3), param_sampler=prior)
    got = ModelDiagram(sim).rollout(policy, 25, T, np.random.default_rng(3), param_sampler=prior)
    assert_same_episodes(want, got)
    assert got.states.shape == (25, T + 1, 2) and got.actions.shape == (25, T, 2)
    assert not np.allclose(got.states[:, :, 0], got.states[:, :, 1])  # a row-major mix-up shows


def _m_pgpe(rollout, **kw):
    env = ContinuousChainWalk("bimodal")
    settings = dict(
        budget_episodes=15,
        n_iterations=3,
        n_artificial=60,
        n_baseline=40,  # two batch sizes: two diagrams, each reused every update
        horizon=T,
        gamma=0.99,
        learning_rate=0.3,
        rng=np.random.default_rng(5),
        test_episodes=20,
        rollout=rollout,
    )
    settings.update(kw)
    model = LSCDE(n_centers=40, sigma=0.3, lam=0.1, random_state=0)
    return m_pgpe(env, model, six_gaussian_policy(), GaussianPrior(np.zeros(6), 1.0), **settings)


def test_m_pgpe_drake_rollout_gives_the_numpy_result():
    numpy_path, drake_path = _m_pgpe("numpy"), _m_pgpe("drake")
    a, b = numpy_path.search, drake_path.search
    np.testing.assert_array_equal(a.params, b.params)
    np.testing.assert_array_equal(a.returns, b.returns)
    np.testing.assert_array_equal(a.baselines, b.baselines)
    np.testing.assert_array_equal(a.gradient_norms, b.gradient_norms)
    np.testing.assert_array_equal(a.test_returns, b.test_returns)
    assert not np.array_equal(a.params[0], a.params[-1])  # it learned something
    with pytest.raises(ValueError, match="rollout must be one of"):
        _m_pgpe("mujoco")


def test_model_diagram_bad_inputs():
    sim = chain_model_env(CHAIN_MODELS["eps_kde"]())
    diagram = ModelDiagram(sim)
    rng = np.random.default_rng(0)
    prior = GaussianPrior(np.zeros(6), 1.0)
    with pytest.raises(TypeError, match="ModelEnv"):
        ModelDiagram(sim.model)
    with pytest.raises(ValueError, match="period"):
        ModelDiagram(sim, period=-1.0)
    with pytest.raises(TypeError, match="sample_with_params"):
        diagram.rollout(UniformBoxPolicy(-5, 5), 3, T, rng, param_sampler=prior)
    with pytest.raises(ValueError, match="n_episodes"):
        diagram.rollout(six_gaussian_policy(), 0, T, rng, param_sampler=prior)
    with pytest.raises(ValueError, match="initial_states"):
        diagram.rollout(six_gaussian_policy(), 3, T, rng, initial_states=np.zeros((2, 1)))

    class NoActionDim:
        stochastic = False

        def sample(self, states, rng):
            return np.zeros((len(states), 1))

    with pytest.raises(TypeError, match="action_dim"):
        diagram.rollout(NoActionDim(), 3, T, rng)
    system = BatchedPolicySystem(4, 1, 1, n_params=6)
    with pytest.raises(ValueError, match=r"params has shape \(3, 6\)"):
        system.set_policy_params(system.CreateDefaultContext(), np.zeros((3, 6)))
    with pytest.raises(TypeError, match="sample_with_params"):
        system.set_policy(UniformBoxPolicy(-5, 5))
    with pytest.raises(ValueError, match="action_dim=2"):
        system.set_policy(DeterministicLinearPolicy(LinearStateFeatures(1), action_dim=2))
    with pytest.raises(ValueError, match="batch_size"):
        BatchedPolicySystem(0, 1, 1)

    class WrongShape(NoActionDim):
        action_dim = 1

        def sample(self, states, rng):
            return np.zeros((len(states), 2))

    with pytest.raises(ValueError, match=r"expected \(3, 1\)"):
        diagram.rollout(WrongShape(), 3, T, rng)
