"""One sampler protocol, ``sample(n, rng) -> (n, B)``, and start states, numpy and Drake."""

import numpy as np
import pytest

from statrl_drake.drake.errors import InvalidSampleError, RolloutError
from statrl_drake.drake.pool import RolloutPool
from statrl_drake.drake.tasks import make_env
from statrl_drake.envs.toy import LinearToyTask
from statrl_drake.features.base import GaussianKernel, LinearStateFeatures, StateActionCopy
from statrl_drake.policies import DeterministicLinearPolicy, GaussianPrior, GibbsPolicy
from statrl_drake.rollout import FixedSamples, FunctionSampler, Sampler, SamplerError, draw_params


@pytest.fixture(scope="module")
def car():
    return make_env("mountain_car")


def _gibbs(env):
    centers = np.random.default_rng(0).uniform(-1.0, 1.0, size=(4, env.observation_dim))
    return GibbsPolicy(StateActionCopy(GaussianKernel(centers, 1.0), env.n_actions))


def test_the_samplers_follow_the_protocol():
    rng = np.random.default_rng(0)
    for sampler in (GaussianPrior([0.0, 1.0]), FunctionSampler(lambda r: r.normal(size=2))):
        assert isinstance(sampler, Sampler)
        assert draw_params(sampler, 3, rng).shape == (3, 2)
    fixed = FixedSamples(np.arange(6.0).reshape(3, 2))
    np.testing.assert_array_equal(fixed.sample(2, rng), [[0, 1], [2, 3]])
    np.testing.assert_array_equal(fixed.sample(1, rng), [[4, 5]])
    with pytest.raises(RuntimeError, match="0 of 3 left"):
        fixed.sample(1, rng)
    # FunctionSampler(fn).sample(n, rng) is n calls of fn(rng), in order.
    a = FunctionSampler(lambda r: r.normal(size=2)).sample(3, np.random.default_rng(4))
    r = np.random.default_rng(4)
    np.testing.assert_array_equal(a, [r.normal(size=2) for _ in range(3)])


def test_a_plain_function_is_refused_with_a_hint(car):
    policy = _gibbs(car)
    with pytest.raises(TypeError, match=r"sample\(n, rng\).*FunctionSampler"):
        car.rollout(policy, 2, 3, np.random.default_rng(0), param_sampler=lambda r: policy.params)
    with pytest.raises(TypeError, match="initial_state_sampler must have a sample"):
        car.rollout(policy, 2, 3, np.random.default_rng(0), initial_state_sampler=lambda r: 0)
    task = LinearToyTask()
    with pytest.raises(TypeError, match="param_sampler must have a sample"):
        task.rollout(DeterministicLinearPolicy(LinearStateFeatures(1), 1), 2, 3,
                     np.random.default_rng(0), param_sampler=lambda r: np.zeros(1))  # fmt: skip


def test_drake_episodes_draw_start_state_then_parameters_from_their_own_stream(car):
    policy = _gibbs(car)
    prior = GaussianPrior(np.zeros(policy.n_params), 0.5)
    episodes = car.rollout(policy, 3, 4, np.random.default_rng(7), param_sampler=prior)
    seeds = np.random.default_rng(7).integers(0, 2**63 - 1, size=3)
    for k, seed in enumerate(seeds):
        stream = np.random.default_rng(int(seed))
        x0 = car.sample_initial_plant_state(stream)
        np.testing.assert_array_equal(episodes.states[k, 0], car.observe(x0))
        np.testing.assert_array_equal(episodes.policy_params[k], prior.sample(1, stream)[0])


def test_fixed_rows_reach_numpy_and_drake_episodes_alike(car):
    rows = np.random.default_rng(1).normal(size=(3, _gibbs(car).n_params))
    drake = car.rollout(
        _gibbs(car), 3, 4, np.random.default_rng(0), param_sampler=FixedSamples(rows)
    )
    np.testing.assert_array_equal(drake.policy_params, rows)
    task = LinearToyTask()
    gains = np.array([[-0.5], [-1.0], [0.2]])
    numpy_ = task.rollout(DeterministicLinearPolicy(LinearStateFeatures(1), 1), 3, 4,
                          np.random.default_rng(0), param_sampler=FixedSamples(gains))  # fmt: skip
    np.testing.assert_array_equal(numpy_.policy_params, gains)


def test_initial_states_given_outright_in_a_drake_env(car):
    x0 = np.array([[-0.5, 0.0], [-0.3, 0.01]])
    episodes = car.rollout(_gibbs(car), 2, 3, np.random.default_rng(0), initial_states=x0)
    np.testing.assert_array_equal(episodes.states[:, 0], car.observe(x0))
    # Nothing is drawn for the start states: the actions match a sampler giving the same.
    rows = iter(x0)
    again = car.rollout(_gibbs(car), 2, 3, np.random.default_rng(0),
                        initial_state_sampler=FunctionSampler(lambda r: next(rows)))  # fmt: skip
    np.testing.assert_array_equal(episodes.states[:, 0], again.states[:, 0])
    with pytest.raises(ValueError, match=r"initial_states has shape \(1, 2\), expected \(2, 2\)"):
        car.rollout(_gibbs(car), 2, 3, np.random.default_rng(0), initial_states=x0[:1])
    with pytest.raises(ValueError, match="not both"):
        car.rollout(_gibbs(car), 2, 3, np.random.default_rng(0), initial_states=x0,
                    initial_state_sampler=FunctionSampler(lambda r: x0[0]))  # fmt: skip
    with pytest.raises(ValueError, match="finite plant states"):
        car.rollout(_gibbs(car), 2, 3, np.random.default_rng(0), initial_states=x0 * np.nan)


def test_a_pool_splits_fixed_rows_and_start_states_with_the_episodes(car):
    policy = _gibbs(car)
    rows = np.random.default_rng(2).normal(size=(5, policy.n_params))
    x0 = np.column_stack([np.linspace(-0.6, -0.4, 5), np.zeros(5)])
    kw = dict(initial_states=x0)
    serial = car.rollout(policy, 5, 6, np.random.default_rng(3),
                         param_sampler=FixedSamples(rows), **kw)  # fmt: skip
    with RolloutPool("mountain_car", n_workers=2) as pool:
        pooled = pool.rollout(policy, 5, 6, np.random.default_rng(3),
                              param_sampler=FixedSamples(rows), **kw)  # fmt: skip
    np.testing.assert_array_equal(pooled.policy_params, rows)
    np.testing.assert_array_equal(pooled.states, serial.states)
    np.testing.assert_array_equal(pooled.actions, serial.actions)


@pytest.mark.parametrize("which", ["param_sampler", "initial_state_sampler"])
@pytest.mark.parametrize("bad", ["nan", "raises", "misshapen"])
def test_a_sampler_failing_after_the_first_episode_keeps_the_finished_ones(car, which, bad):
    """Before: a NaN from the third draw was a bare ValueError and the two finished
    episodes were lost (the draws were outside the rollout's error handling)."""
    policy = _gibbs(car)
    good = np.full(policy.n_params, 0.1) if which == "param_sampler" else np.array([-0.5, 0.0])
    calls = []

    def draw(rng):
        calls.append(1)
        if len(calls) < 3:
            return good
        if bad == "raises":
            raise RuntimeError("out of rows")
        return np.full(good.size, np.nan) if bad == "nan" else good[:1]

    with pytest.raises(InvalidSampleError, match="mountain_car: episode 2: ") as caught:
        car.rollout(policy, 4, 3, np.random.default_rng(0), **{which: FunctionSampler(draw)})
    error = caught.value
    assert isinstance(error, RolloutError) and isinstance(error, SamplerError)
    assert isinstance(error, ValueError)  # what a bad draw was before
    assert error.episode == 2 and error.episodes.n_episodes == 2
    message = {"nan": "NaN", "raises": "out of rows", "misshapen": ""}[bad]
    assert message in str(error)
    again = car.rollout(policy, 2, 3, np.random.default_rng(0), **{which: FunctionSampler(
        lambda rng: good)})  # fmt: skip
    np.testing.assert_array_equal(error.episodes.states, again.states)
