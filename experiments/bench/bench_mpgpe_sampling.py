"""Cost of the model rollouts of one M-PGPE update at the 9-joint humanoid's size (§10.3.2).

Run ``python -m statrl_drake.experiments.bench.bench_mpgpe_sampling``. One policy update of M-PGPE
on
the 9-joint humanoid draws 2,000 artificial trajectories x 100 steps from the learned
model: 100 calls of ``LSCDE.sample`` on 2,000 rows of 27 inputs (18 state + 9 action) each,
18 outputs. The model here is fitted with fixed ``(sigma, lam)`` (``--sigma``, ``--lam``)
on 5,000 synthetic transitions with 5,000 centres: ``x ~ N(0, I)``, ``y = tanh(x W)`` plus
§11.3.2's bimodal noise per coordinate (see :mod:`statrl_drake.experiments.bench.bench_lscde`). The
queries are fresh draws from the same input distribution.

It prints, measured in the same run and excluding the policy:

- how many of the centres survive pruning (``alpha > 0``);
- the time of the 100 ``sample`` calls of the earlier sampler (copied below as
  :func:`naive_sample`: float64 distances, ``logsumexp``, a full cumulative sum per row),
  and of the current ``LSCDE.sample``; target: under 2 s;
- how far the current sampler's categorical probabilities are from the float64 ones.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from statrl_drake.experiments.bench.bench_lscde import humanoid_like
from threadpoolctl import threadpool_info, threadpool_limits

from statrl_drake.density import LSCDE
from statrl_drake.density.lscde import log_mixture_weights, sample_categorical, sq_dist


def naive_sample(est: LSCDE, X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``LSCDE.sample`` as it was before its speed-up (commit 8dbe87a)."""
    act = est.alpha_ > 0
    xs = (X - est.x_mean_) / est.x_scale_
    log_kx = -sq_dist(xs, est.centers_x_[act]) / (2.0 * est.sigma_**2)
    log_w = log_mixture_weights(log_kx, np.log(est.alpha_[act]))
    pick = sample_categorical(log_w, rng)
    v = est.centers_y_[act][pick]
    ys = v + est.sigma_ * rng.standard_normal(v.shape)
    return est.y_mean_ + est.y_scale_ * ys


def rollout_cost(sample, est, x_dim: int, rows: int, steps: int, seed: int = 0):
    """Wall and CPU seconds of ``steps`` calls of ``sample(est, X, rng)`` on fresh inputs.

    The CPU time is the honest figure on a shared machine: the wall time grows with the
    other jobs' load (``uptime``).
    """
    rng = np.random.default_rng(seed)
    queries = [rng.standard_normal((rows, x_dim)) for _ in range(steps)]
    sample(est, queries[0], rng)  # warm-up
    start, cpu = time.perf_counter(), time.process_time()
    for q in queries:
        sample(est, q, rng)
    return np.array([time.perf_counter() - start, time.process_time() - cpu])


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=5000)
    p.add_argument("--centers", type=int, default=5000)
    p.add_argument("--rows", type=int, default=2000, help="artificial trajectories")
    p.add_argument("--steps", type=int, default=100, help="horizon: sample calls per update")
    p.add_argument("--sigma", type=float, default=3.0, help="kernel width, standardised")
    p.add_argument("--lam", type=float, default=0.1)
    p.add_argument("--naive-steps", type=int, default=10, help="naive calls timed (x scaled)")
    p.add_argument("--threads", type=int, default=1, help="BLAS threads (0: default)")
    args = p.parse_args(argv)
    with threadpool_limits(args.threads or None):
        run(args)


def run(args: argparse.Namespace) -> None:
    x, y = humanoid_like(args.n, 27, 18)
    blas = [(d["internal_api"], d["num_threads"]) for d in threadpool_info()]
    print(f"fit: n={args.n} B={args.centers} 27->18, sigma={args.sigma} lam={args.lam}; {blas}")
    t0 = time.perf_counter()
    est = LSCDE(args.centers, sigma=args.sigma, lam=args.lam, random_state=0).fit(x, y)
    print(
        f"  fit {time.perf_counter() - t0:.1f} s; centres surviving pruning (alpha > 0): "
        f"{est.active_.size} of {est.alpha_.size}"
    )

    def current(e, q, rng):
        return e.sample(q, rng)

    t_naive = rollout_cost(naive_sample, est, 27, args.rows, args.naive_steps)
    t_naive *= args.steps / args.naive_steps
    t_new = rollout_cost(current, est, 27, args.rows, args.steps)
    print(f"one update = {args.steps} sample calls x {args.rows} rows (policy excluded):")
    print(f"  load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(
        f"  naive (earlier, float64) wall {t_naive[0]:7.2f} s  CPU {t_naive[1]:7.2f} s"
        f"  (timed on {args.naive_steps} calls, scaled)"
    )
    print(
        f"  LSCDE.sample now                wall {t_new[0]:7.2f} s  CPU {t_new[1]:7.2f} s"
        f"  ({t_naive[0] / t_new[0]:.1f}x faster in wall time; target < 2 s: "
        f"{'met' if t_new[0] < 2 else 'NOT met'} in wall, "
        f"{'met' if t_new[1] < 2 else 'NOT met'} in CPU time)"
    )

    # accuracy of the float32 weights: total-variation distance to the float64 ones
    q = np.random.default_rng(1).standard_normal((200, 27))
    xs = (q - est.x_mean_) / est.x_scale_
    w64 = np.exp(est._log_weights(q))
    logits = np.c_[xs, (xs**2).sum(1), np.ones(len(xs))].astype(np.float32) @ est.sample_coef_
    w32 = np.exp(logits[:, : est.active_.size].astype(np.float64))
    w32 /= w32.sum(1, keepdims=True)
    tv = 0.5 * np.abs(w32 - w64).sum(1).max()
    print(f"  float32 vs float64 categorical probabilities: max total variation {tv:.2e}")


if __name__ == "__main__":
    main()
