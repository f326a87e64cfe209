"""Shared parts of the CB-i reaching experiments of §9.3.3 (fig9_6, fig9_9).

Policy (§9.3.3.1): linear in the state, ``a = theta^T phi(s)`` with the book's
``phi(s) = s`` (the 2 or 9 joint angles and velocities), deterministic for the PGPE methods
and Gaussian ``N(mu^T s, sigma^2 I)`` for IW-REINFORCE-OB. The task's start pose is not
exactly ``s = 0`` (see :class:`statrl_drake.drake.humanoid.HumanoidReach2Dof`), otherwise no
linear policy could move the robot from it.

Initial prior (§9.3.3.1): mean ``eta ~ N(0, I)``, deviations ``tau = 1``; IW-REINFORCE-OB
starts its mean at the same ``eta`` with ``sigma = 1``. Performance: the mean discounted
return (gamma 0.9) of 50 fresh test episodes drawn from the current prior (or Gaussian
policy), never used for learning.
"""

from __future__ import annotations

import functools
import pathlib

import numpy as np
from statrl_drake.experiments._curves import plot_curves, summarize_curves

from statrl_drake.features import LinearStateFeatures
from statrl_drake.policies import DeterministicLinearPolicy, GaussianLinearPolicy, GaussianPrior

METHOD_LABELS = {
    "iw_reinforce_ob": "IW-REINFORCE-OB",
    "niw_pgpe_ob": "NIW-PGPE-OB",
    "pgpe_ob": "PGPE-OB",
    "iw_pgpe_ob": "IW-PGPE-OB",
    "iw_pgpe_ob_truncated": "truncated IW-PGPE-OB (c = 2)",
    "cma_es": "CMA-ES (outside baseline)",
}


@functools.lru_cache(maxsize=4)
def task_env(name: str):
    """One Drake env per task and process: pydrake never frees diagrams with Python systems."""
    from statrl_drake.drake import make_env

    return make_env(name)


def features(env) -> LinearStateFeatures:
    return LinearStateFeatures(env.observation_dim)


def deterministic_policy(env) -> DeterministicLinearPolicy:
    return DeterministicLinearPolicy(features(env), env.action_dim)


def test_return_prior(env, eta_tau: np.ndarray, n: int, horizon: int, gamma: float, rng) -> float:
    prior = GaussianPrior.from_params(eta_tau)
    episodes = env.rollout(deterministic_policy(env), n, horizon, rng, param_sampler=prior)
    return float(np.mean(episodes.returns(gamma)))


def test_return_gaussian(env, params: np.ndarray, n: int, horizon: int, gamma: float, rng):
    policy = GaussianLinearPolicy(features(env), env.action_dim)
    policy.params = params
    return float(np.mean(env.rollout(policy, n, horizon, rng).returns(gamma)))


def test_iterations(config) -> list[int]:
    """The iterations whose policies are tested: every ``test_every``, and the last."""
    iterations = list(range(0, config.n_iterations + 1, config.test_every))
    if iterations[-1] != config.n_iterations:
        iterations.append(config.n_iterations)
    return iterations


def run_method(
    method: str, env, config, rng: np.random.Generator, eta0: np.ndarray, tick=None
) -> dict:
    """Learn with one method; return its test curve (every ``test_every`` iterations).

    ``tick()`` (optional) is called when the learner has finished and after each test."""
    from statrl_drake.search import pgpe, reinforce

    horizon, gamma = config.horizon, config.gamma
    test_rng = np.random.default_rng(rng.integers(2**63))
    iterations = test_iterations(config)

    def scored(value: float) -> float:
        if tick is not None:
            tick()
        return value

    def tested(result, test_return) -> dict:
        """The learned rows' test returns at ``iterations``, by ``test_return``."""
        scored(0.0)
        curve = [
            scored(test_return(env, result.params[it], config.test_episodes, horizon, gamma,
                               test_rng))
            for it in iterations
        ]  # fmt: skip
        return {"iterations": iterations, "test_return": curve, "final": result.params[-1].tolist()}

    if method == "cma_es":
        from statrl_drake.search.cmaes import cma_es

        result = cma_es(
            env,
            deterministic_policy(env),
            x0=eta0,
            sigma0=1.0,
            episode_budget=config.n_iterations * config.n_episodes,
            horizon=horizon,
            gamma=gamma,
            rng=rng,
            popsize=config.cma_popsize,
        )
        scored(0.0)
        # Score the means at the same episode counts as the other methods' test points.
        spent = np.concatenate([[0], np.cumsum(result.n_samples)])
        curve = []
        for it in iterations:
            row = int(np.searchsorted(spent, it * config.n_episodes, side="right") - 1)
            policy = deterministic_policy(env)
            policy.params = result.params[row]
            episodes = env.rollout(policy, 1, horizon, test_rng)  # deterministic task
            curve.append(scored(float(episodes.returns(gamma)[0])))
        return {"iterations": iterations, "test_return": curve, "final": result.params[-1].tolist()}
    # Both gradient methods: the optimal baseline, the config's steps and budget.
    learning = dict(n_iterations=config.n_iterations, n_episodes=config.n_episodes,
                    horizon=horizon, gamma=gamma, learning_rate=config.learning_rate, rng=rng,
                    baseline="optimal")  # fmt: skip
    if method == "iw_reinforce_ob":
        policy = GaussianLinearPolicy(features(env), env.action_dim)
        policy.params = np.append(eta0, 1.0)
        result = reinforce(env, policy, reuse="all", importance=True, **learning)
        return tested(result, test_return_gaussian)
    settings = {
        "pgpe_ob": dict(reuse=None, importance=False, truncate=None),
        "niw_pgpe_ob": dict(reuse=config.reuse, importance=False, truncate=None),
        "iw_pgpe_ob": dict(reuse=config.reuse, importance=True, truncate=None),
        "iw_pgpe_ob_truncated": dict(reuse=config.reuse, importance=True, truncate=2.0),
    }[method]
    prior = GaussianPrior(eta0, np.ones_like(eta0))
    result = pgpe(env, deterministic_policy(env), prior, **settings, **learning)
    return tested(result, test_return_prior)


def run_trial(task: str, config, seed: int, progress=None) -> dict:
    """Every method from one random initial prior mean; ``progress(done, total)`` counts
    each method's learning and each of its tests (``total = len(methods) * (1 +
    len(test_iterations(config)))``)."""
    rng = np.random.default_rng(seed)
    env = task_env(task)
    n_params = deterministic_policy(env).n_params
    eta0 = rng.standard_normal(n_params)  # the book's random initial prior mean
    total = len(config.methods) * (1 + len(test_iterations(config)))
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)

    return {
        m: run_method(m, env, config, np.random.default_rng(rng.integers(2**63)), eta0, tick)
        for m in config.methods
    }


def summarize(config, trials: list[dict]) -> dict:
    curves = {m: [t[m]["test_return"] for t in trials] for m in config.methods}
    return summarize_curves(config.methods, curves, trials[0][config.methods[0]]["iterations"])


def plot(config, summary: dict, title: str, path: pathlib.Path) -> list:
    return plot_curves(
        summary,
        METHOD_LABELS,
        title,
        f"iteration ({config.n_episodes} new episodes each)",
        "return (mean and standard error)",
        path,
        dotted=("cma_es",),
    )


def record_final(task: str, trials: list[dict], method: str, path: pathlib.Path) -> list:
    """Meshcat HTML of trial 0's final deterministic policy (the prior mean) for ``method``."""
    from statrl_drake.drake import record

    env = task_env(task)
    policy = deterministic_policy(env)
    final = np.array(trials[0][method]["final"])
    record(env, policy, path, seed=0, params=final[: policy.n_params])
    return [path]
