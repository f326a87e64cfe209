"""Throughput of the batched §4.5 tasks: swing-up pendulum and mountain car.

Run ``python -m statrl_drake.experiments.bench.bench_classic``. Collects 1,000 episodes of 100
steps (the
book's ``T``) of each task at once under a uniform random policy, and under a Gibbs policy
over the book's Gaussian state-action basis (which also evaluates ``log_prob`` every step),
and prints episodes/s and steps/s, best of a few repeats.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from statrl_drake.envs.classic import BookMountainCar, BookPendulum
from statrl_drake.policies import DiscretePolicy, GibbsPolicy, UniformPolicy


def time_rollout(env, policy: DiscretePolicy, n_episodes: int, horizon: int, repeats: int) -> float:
    """Best-of-``repeats`` wall time [s] of one ``env.rollout`` call."""
    best = np.inf
    for k in range(repeats):
        rng = np.random.default_rng(k)
        start = time.perf_counter()
        env.rollout(policy, n_episodes, horizon, rng)
        best = min(best, time.perf_counter() - start)
    return best


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--horizon", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    results: dict[str, dict[str, float]] = {}
    print(f"{args.episodes} episodes x {args.horizon} steps, best of {args.repeats}")
    for env in (BookPendulum(), BookMountainCar()):
        features = env.book_features()
        theta = np.random.default_rng(0).standard_normal(features.n_features)
        policies = {"uniform": UniformPolicy(env.n_actions), "gibbs": GibbsPolicy(features, theta)}
        for name, policy in policies.items():
            seconds = time_rollout(env, policy, args.episodes, args.horizon, args.repeats)
            key = f"{type(env).__name__} {name}"
            results[key] = {
                "episodes_per_s": args.episodes / seconds,
                "steps_per_s": args.episodes * args.horizon / seconds,
            }
            print(
                f"  {key:24s} {results[key]['episodes_per_s']:10.0f} episodes/s"
                f"  {results[key]['steps_per_s'] / 1e6:6.2f} M steps/s"
            )
    return results


if __name__ == "__main__":
    main()
