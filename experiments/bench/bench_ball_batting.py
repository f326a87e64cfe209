"""Benchmarks of the ball-batting robot and of active learning on it (book §5.3):
``python -m statrl_drake.experiments.bench.bench_ball_batting [--quick] [--trial]``.

Prints

1. episodes per second of the Drake ball batting (T = 10 decisions of 10 contact-resolved
   7.5 ms steps), under the book's initial policy (epsilon-greedy 0.15 over its 110 bases);
2. one active-learning round at the book's largest round (N = 10, K = 4 candidates, 5
   reward-free draws): the simulation of the 200 reward-free episodes, the J computation on
   them alone, the round's own simulation (its N episodes) and SRPI's evaluation (11-point
   IWCV, 5 folds); and the same J computation at the last round (45 kept episodes);
3. the projected time of one Fig. 5.7 trial (both strategies, AL and PL, 20 test episodes
   after each of the 7 rounds) from those rates, and of the full 500 trials on 2 workers;
   with ``--trial`` also one real trial, timed.

BLAS is limited to one thread, as the runner does inside trials. Times are CPU seconds of
this process (the machine may be shared; wall time would measure the other jobs).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from threadpoolctl import threadpool_limits

from statrl_drake.drake import make_env
from statrl_drake.policies import EpsilonGreedyPolicy
from statrl_drake.value import IllConditionedWarning, ReuseStore
from statrl_drake.value.active import EPSILON_OFFSETS, epsilon_candidates, estimate_j

DECREASING = (10, 10, 7, 7, 7, 4, 4)
FIXED = (7,) * 7


def best_of(repeats: int, fn) -> float:
    """The least CPU time of this process over ``repeats`` runs of ``fn`` [s]: on a shared
    machine wall time measures the other jobs, CPU time what an idle core would take."""
    times = []
    for _ in range(repeats):
        start = time.process_time()
        fn()
        times.append(time.process_time() - start)
    return min(times)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer episodes per timing")
    parser.add_argument("--trial", action="store_true", help="also time one full trial")
    args = parser.parse_args(argv)
    episodes, repeats, draws = (10, 1, 2) if args.quick else (40, 3, 5)
    env = make_env("ball_batting")
    features = env.book_features()
    policy = EpsilonGreedyPolicy(features, np.ones(features.n_features), epsilon=0.15)
    rng = np.random.default_rng(0)
    env.rollout(policy, 1, 10, rng)  # builds the diagram

    t = best_of(repeats, lambda: env.rollout(policy, episodes, 10, rng))
    rate = episodes / t
    print(
        f"1. ball batting: {rate:.1f} episodes/s ({1e3 / rate:.1f} ms per episode of 10 x 10 steps)"
    )

    n, k = 10, len(EPSILON_OFFSETS)
    candidates = epsilon_candidates(features, policy.params, 0.15)
    start = time.process_time()
    pool = {
        (c, r): env.rollout(cand, n, 10, rng)
        for c, cand in enumerate(candidates)
        for r in range(draws)
    }
    t_draws = time.process_time() - start
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        t_j = best_of(repeats, lambda: estimate_j(
            features, policy, candidates, lambda cand, c, r: pool[(c, r)], 1.0, draws))  # fmt: skip
        batch = env.rollout(policy, n, 10, rng)
        t_round = best_of(repeats, lambda: env.rollout(policy, n, 10, rng))
        store = ReuseStore(features)
        store.add(batch)
        t_iwcv = best_of(repeats, lambda: store.iwcv(policy, 1.0, rng=np.random.default_rng(0)))
        kept = [env.rollout(policy, m, 10, rng) for m in DECREASING[:-1]]
        t_j_last = best_of(repeats, lambda: estimate_j(
            features, policy, candidates, lambda cand, c, r: pool[(c, r)], 1.0, draws,
            previous=kept))  # fmt: skip
    print(f"2. one active-learning round, N = {n}, K = {k}, {draws} reward-free draws:")
    print(f"   simulating the {k * draws * n} reward-free episodes  {t_draws:7.2f} s")
    print(f"   J of the {k} candidates (all draws)          {t_j:7.3f} s")
    print(f"   J at the last round (45 kept episodes)     {t_j_last:7.3f} s")
    print(f"   the round's own {n} episodes               {t_round:7.3f} s")
    print(f"   SRPI evaluation (IWCV, 11 nu, 5 folds)     {t_iwcv:7.3f} s")

    per_strategy = {}
    for name, sched in (("decreasing", DECREASING), ("fixed", FIXED)):
        total = sum(sched)
        al = total * (1 + k * 5) + 20 * len(sched)
        pl = total + 20 * len(sched)
        per_strategy[name] = al + pl
    n_eps = sum(per_strategy.values())
    overhead = 2 * 7 * (t_j_last + t_iwcv) + 2 * 7 * t_iwcv  # AL's J and IWCV, PL's IWCV
    trial = n_eps / rate + overhead
    print(f"3. one Fig. 5.7 trial: {n_eps} episodes ({per_strategy}) ~ {n_eps / rate:.0f} s of"
          f" simulation + ~{overhead:.0f} s of learning = ~{trial:.0f} s on one core")  # fmt: skip
    print(f"   500 trials on 2 workers: ~{500 * trial / 2 / 3600:.1f} h")
    if args.trial:
        from statrl_drake.experiments import fig5_7

        start, wall = time.process_time(), time.perf_counter()
        fig5_7.run_trial(fig5_7.Config(), 0)
        cpu, wall = time.process_time() - start, time.perf_counter() - wall
        print(f"   one real trial (seed 0): {cpu:.0f} s CPU ({wall:.0f} s wall)")


if __name__ == "__main__":
    with threadpool_limits(limits=1, user_api="blas"):
        main()
