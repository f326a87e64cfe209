"""One sample-reuse policy iteration round on the swing-up pendulum: IWCV over the nu grid.

The data are 10 rounds of episodes of the book's pendulum equations (§4.5.1, batched numpy),
each round from its own random Gibbs policy, so every stored episode has non-trivial
importance weights under the evaluated policy. One SRPI round is what :func:`srpi` does
after collecting: evaluate the new policy on the stored rows (its probabilities at every
stored state, psi-hat, per-decision weights), 5-fold IWCV over the book's 11 values of nu,
the AIW fit at the chosen nu, and the Gibbs improvement. Adding a batch to the store (its
state features, computed once) is timed separately.

Sizes: the target size is 1,000 episodes x 100 steps (10 rounds of 100) with the book's
basis, 16 centres x 3 actions = 48 functions (the book's "forty-eight kernels"); also the
book's own data size, 10 rounds of N = 10 (100 episodes), and a 48-centre basis
(8 x 6 grid, 144 functions). Target: under 1 s per round with BLAS on one thread.

    python -m statrl_drake.experiments.bench.bench_srpi [--repeats R]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from statrl_drake.envs.classic import BookPendulum  # noqa: E402
from statrl_drake.features import GaussianKernel, StateActionCopy, gaussian_grid_centers  # noqa: E402
from statrl_drake.policies import GibbsPolicy  # noqa: E402
from statrl_drake.value import NU_GRID, ReuseStore, improve  # noqa: E402


def _features(kind: str) -> StateActionCopy:
    if kind == "book":
        return BookPendulum().book_features()
    centers = gaussian_grid_centers(
        np.linspace(0, 2 * np.pi, 8), np.linspace(-3 * np.pi, 3 * np.pi, 6)
    )
    return StateActionCopy(GaussianKernel(centers, np.pi), 3)


def bench(n_rounds: int, per_round: int, kind: str, repeats: int) -> dict:
    env = BookPendulum()
    features = _features(kind)
    rng = np.random.default_rng(0)
    batches = [
        env.rollout(
            GibbsPolicy(features, rng.normal(size=features.n_features)), per_round, 100, rng
        )
        for _ in range(n_rounds)
    ]
    store = ReuseStore(features)
    t0 = time.perf_counter()
    for batch in batches:
        store.add(batch)
    store.data()  # the concatenation, done once per round in a run
    add_time = (time.perf_counter() - t0) / n_rounds
    policy = GibbsPolicy(features, rng.normal(size=features.n_features))
    times = []
    for r in range(repeats):
        t0 = time.perf_counter()
        cv = store.iwcv(policy, 0.95, NU_GRID, 5, np.random.default_rng(r))
        improve(features, cv.theta, "gibbs", tau=1.0)
        times.append(time.perf_counter() - t0)
    return {
        "episodes": store.n_episodes,
        "rows": store.n_rows,
        "B": features.n_features,
        "add_per_batch_s": add_time,
        "round_median_s": float(np.median(times)),
        "round_min_s": float(np.min(times)),
        "best_nu": cv.best_nu,
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    print(f"load average: {os.getloadavg()[0]:.2f} (2 cores); BLAS threads: 1")
    print(f"{'data':34s} {'B':>4s} {'rows':>7s} {'add/batch':>10s} {'round med':>10s} {'min':>7s}")
    for label, rounds, per_round, kind in (
        ("10 rounds x 100 episodes (target)", 10, 100, "book"),
        ("10 rounds x 10 episodes (book)", 10, 10, "book"),
        ("10 rounds x 100, 48 centres", 10, 100, "wide"),
    ):
        r = bench(rounds, per_round, kind, args.repeats)
        print(
            f"{label:34s} {r['B']:4d} {r['rows']:7d} {r['add_per_batch_s']:9.3f}s "
            f"{r['round_median_s']:9.3f}s {r['round_min_s']:6.3f}s"
        )
    print("target: one round (IWCV over 11 nu, 5 folds, AIW fit, improvement) under 1 s")


if __name__ == "__main__":
    main()
