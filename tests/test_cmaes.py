"""CMA-ES baseline: reaches the LQ optimum within its budget, deterministically."""

import numpy as np
import pytest

from statrl_drake.envs.lq import peer_benchmark_lq
from statrl_drake.features import LinearStateFeatures
from statrl_drake.policies import DeterministicLinearPolicy

pytest.importorskip("cma")
from statrl_drake.search.cmaes import cma_es  # noqa: E402


def run(seed, budget=300):
    env = peer_benchmark_lq()
    policy = DeterministicLinearPolicy(LinearStateFeatures(1), 1)
    result = cma_es(
        env,
        policy,
        x0=np.zeros(1),
        sigma0=1.0,
        episode_budget=budget,
        horizon=20,
        gamma=0.9,
        rng=np.random.default_rng(seed),
        popsize=6,
        test_episodes=1,
    )
    return env, result


def test_reaches_the_riccati_gain_within_budget():
    env, result = run(0)
    assert np.sum(result.n_samples) == 300
    assert abs(result.params[-1, 0] - env.riccati_gain()) < 1e-3
    assert result.test_returns[-1] > result.test_returns[0]


def test_same_seed_same_run_and_partial_last_generation():
    _, a = run(3, budget=100)
    _, b = run(3, budget=100)
    np.testing.assert_array_equal(a.params, b.params)
    assert np.sum(a.n_samples) == 100 and np.all(a.n_samples <= 6)


def test_the_search_protocol_callback_and_result():
    from statrl_drake.search.common import SearchResult

    seen = []

    def stop_after_three(step):
        seen.append((step.iteration, step.info["episodes"], step.test_return is not None))
        return step.iteration == 2

    env = peer_benchmark_lq()
    policy = DeterministicLinearPolicy(LinearStateFeatures(1), 1)
    result = cma_es(env, policy, x0=np.zeros(1), sigma0=1.0, episode_budget=300, horizon=20,
                    gamma=0.9, rng=np.random.default_rng(0), popsize=6, test_episodes=1,
                    callback=stop_after_three)  # fmt: skip
    assert isinstance(result, SearchResult) and result.n_iterations == 3
    assert seen == [(0, 6, True), (1, 12, True), (2, 18, True)]
    np.testing.assert_allclose(result.gradient_norms, np.abs(np.diff(result.params[:, 0])))
    assert result.test_returns.shape == (4,) and np.all(result.effective_sample_sizes > 1)


@pytest.mark.parametrize(
    ("x0", "sigma0", "message"), [(np.zeros(2), 1.0, "x0"), (np.zeros(1), 0.0, "sigma0")]
)
def test_bad_inputs(x0, sigma0, message):
    env = peer_benchmark_lq()
    policy = DeterministicLinearPolicy(LinearStateFeatures(1), 1)
    with pytest.raises(ValueError, match=message):
        cma_es(env, policy, x0=x0, sigma0=sigma0, episode_budget=10, horizon=5, gamma=0.9,
               rng=np.random.default_rng(0))  # fmt: skip
