"""Throughput of batched tabular rollouts: chain-walk steps per second.

Run ``python -m statrl_drake.experiments.bench.bench_tabular``. Collects 1,000 episodes of 1,000
steps on
the §5.1.5 chain walk with a uniform policy and with a Gibbs policy over the book's 12
Gaussian basis functions (§5.1.5), and prints steps/s for each (the target is above one
million). The Gibbs rollout also evaluates ``log_prob`` at every step, as importance
weighting needs.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np
from statrl_drake.experiments.bench.bench_classic import time_rollout as best_rollout_time

from statrl_drake.envs import TabularMDP, chain_walk_ch5
from statrl_drake.features.base import (
    ConstantFeature,
    FeatureConcat,
    GaussianKernel,
    StateActionCopy,
)
from statrl_drake.policies import DiscretePolicy, GibbsPolicy, TabularPolicy, UniformPolicy


def book_gibbs_policy(seed: int = 0, tau: float = 1.0) -> GibbsPolicy:
    """Gibbs policy over the 12 basis functions of §5.1.5 with random ``theta``."""
    kernels = GaussianKernel(np.array([1.0, 3.0, 5.0, 7.0, 9.0]), sigma=1.5)
    features = StateActionCopy(FeatureConcat([kernels, ConstantFeature()]), n_actions=2)
    theta = np.random.default_rng(seed).standard_normal(features.n_features)
    return GibbsPolicy(features, theta, tau=tau)


def time_rollout(
    mdp: TabularMDP, policy: DiscretePolicy, n_episodes: int, horizon: int, repeats: int
) -> float:
    """Best-of-``repeats`` steps/s of ``mdp.rollout`` (steps = episodes x horizon)."""
    return n_episodes * horizon / best_rollout_time(mdp, policy, n_episodes, horizon, repeats)


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--horizon", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    mdp = chain_walk_ch5()
    policies: dict[str, Callable[[], DiscretePolicy]] = {
        "uniform": lambda: UniformPolicy(2),
        "tabular": lambda: TabularPolicy(np.full((10, 2), 0.5)),
        "gibbs (12 Gaussian bases)": book_gibbs_policy,
    }
    results = {}
    print(f"chain walk ch5, {args.episodes} episodes x {args.horizon} steps")
    for name, make in policies.items():
        rate = time_rollout(mdp, make(), args.episodes, args.horizon, args.repeats)
        results[name] = rate
        print(f"  {name:28s} {rate / 1e6:6.2f} M steps/s")
    return results


if __name__ == "__main__":
    main()
