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
- how far the current sampler's categorical probabilities are from the float64 ones;
- the truncated sampler (``sampler="truncated"``, ``--tol``) beside the exact one: CPU
  time and ratio, the bound on the dropped mass, and the float32 matrix product alone,
  the floor of any sampler that computes every weight.

:func:`index_study` (also run by :mod:`bench_mpgpe` on the real humanoid model with
``--indexes``) measures what the spatial indexes that could avoid that product would keep.
"""

from __future__ import annotations

import argparse
import copy
import os
import time

import numpy as np
from statrl_drake.experiments.bench.bench_lscde import humanoid_like
from threadpoolctl import threadpool_info, threadpool_limits

from statrl_drake.density import LSCDE
from statrl_drake.density.kernels import log_mixture_weights, sample_categorical, sq_dist

TOL = 1e-4
"""The truncated sampler's tolerance benchmarked by default (the default ``sampler_tol``)."""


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
    p.add_argument("--tol", type=float, default=TOL, help="truncated sampler's sampler_tol")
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

    # the truncated sampler on the same model and queries, alternating with the exact one
    trunc = copy.deepcopy(est)
    trunc.sampler, trunc.sampler_tol = "truncated", args.tol
    cpu = {"exact": [], "truncated": []}
    for _ in range(2):
        for name, e in (("exact", est), ("truncated", trunc)):
            cpu[name].append(rollout_cost(current, e, 27, args.rows, args.steps)[1])
    floor = gemm_cost(est, 27, args.rows, args.steps)
    t_e, t_t = min(cpu["exact"]), min(cpu["truncated"])
    _, bound = trunc.sample_components(q, 0)
    print(
        f"  exact sampler CPU {t_e:.2f} s, truncated (tol {args.tol:g}) {t_t:.2f} s: "
        f"{t_e / t_t:.2f}x (best of 2 each, alternating); dropped-mass bound max "
        f"{bound.max():.1e}; the float32 matrix product alone {floor:.2f} s "
        f"({floor / t_e:.0%} of the exact sampler)"
    )


def gemm_cost(est: LSCDE, x_dim: int, rows: int, steps: int, seed: int = 0) -> float:
    """CPU seconds of the float32 weight matrix product of ``steps`` sample calls alone
    (``[x, |x|^2, 1] @ sample_coef_`` on fresh inputs, in the truncated sampler's chunks):
    what a sampler that computes every centre's weight cannot go below."""
    from statrl_drake.density._sampling import _TRUNCATED_CHUNK_ELEMENTS

    rng = np.random.default_rng(seed)
    width = est.sample_coef_.shape[1]
    chunk = max(1, min(rows, _TRUNCATED_CHUNK_ELEMENTS // width))
    buf = np.empty((chunk, width), dtype=np.float32)
    xa = [
        np.c_[xs, (xs**2).sum(1), np.ones(rows)].astype(np.float32)
        for xs in (rng.standard_normal((rows, x_dim)) for _ in range(steps))
    ]
    cpu = time.process_time()
    for a in xa:
        for start in range(0, rows, chunk):
            stop = min(rows, start + chunk)
            np.matmul(a[start:stop], est.sample_coef_, out=buf[: stop - start])
    return time.process_time() - cpu


def index_study(est: LSCDE, X: np.ndarray, tol: float) -> None:
    """Print what each way of finding the centres that matter keeps, for queries ``X``.

    A centre may be dropped from a row when its weight is below ``tol / B`` of the row's
    largest (the rule of ``sampler="truncated"``; dropped mass <= ``tol``). The spatial
    indexes must find the kept ones from lower bounds on the distance:

    - the ideal: the fewest centres whose mass reaches ``1 - tol`` (sorted weights), and
      the truncation rule's kept fraction (exact weights, from the matrix product);
    - ``cKDTree`` over the 27-D centres: CPU time per 1,000 rows of the 1-nearest-neighbour
      query (the row's reference weight) and of the ball query at the radius the rule
      needs (counts only), and the candidates it returns;
    - clusters of centres (k-means, a ball tree's leaves): the triangle inequality
      ``|x - u| >= |x - c| - r`` excludes a cluster; the fraction of centres not excluded;
    - projections onto the centres' top ``k`` principal axes plus the residual's norm
      (``|x - u|^2 >= |P(x - u)|^2 + (|Qx| - |Qu|)^2``, a ``k + 1``-column product): the
      fraction of centres not excluded.
    """
    from scipy.cluster.vq import kmeans2
    from scipy.spatial import cKDTree

    u, log_a = est.active_centers_x_, est.active_log_alpha_
    b, s2 = len(u), 2.0 * est.sigma_**2
    xs = (X - est.x_mean_) / est.x_scale_
    d2 = sq_dist(xs, u)
    z = log_a[None] - d2 / s2
    top = z.max(1, keepdims=True)
    p = np.exp(z - top)
    p /= p.sum(1, keepdims=True)
    need = (np.cumsum(np.sort(p, 1), 1) > tol).sum(1)
    cut = np.log(tol / b)  # log weight relative to the row's largest
    kept = (z - top >= cut).mean()
    print(f"  finding the centres that matter, tol {tol:g}, {len(xs)} query rows, {b} centres:")
    print(
        f"    ideal (fewest centres holding 1 - tol of the mass): {need.mean() / b:.1%} "
        f"(row median {np.median(need):.0f}); the truncation rule: {kept:.1%}"
    )
    # with the largest alpha, a centre at squared distance r2 weighs at most
    # exp(max log alpha - r2 / s2): below tol / b of the nearest centre's weight beyond r2
    tree = cKDTree(u)
    cpu = time.process_time()
    dist, near = tree.query(xs, k=1)
    t_nn = time.process_time() - cpu
    ref = log_a[near] - dist**2 / s2
    r2 = s2 * (log_a.max() - ref - cut)
    cpu = time.process_time()
    count = tree.query_ball_point(xs, np.sqrt(r2), return_length=True)
    t_ball = time.process_time() - cpu
    scale = 1000.0 / len(xs)
    print(
        f"    cKDTree (27-D): 1-NN {t_nn * scale * 1e3:.0f} ms, ball count "
        f"{t_ball * scale * 1e3:.0f} ms CPU per 1,000 rows; candidates {count.mean() / b:.1%}"
    )
    ub_rel = log_a.max() - top  # bound on a centre's log weight above the row's largest
    for n_clusters in (64, 256, 1024):
        centre, label = kmeans2(u, n_clusters, seed=1, minit="++", iter=20)
        size = np.bincount(label, minlength=n_clusters)
        radius = np.zeros(n_clusters)
        np.maximum.at(radius, label, np.sqrt(((u - centre[label]) ** 2).sum(1)))
        lower = np.maximum(0.0, np.sqrt(sq_dist(xs, centre)) - radius) ** 2
        alive = (ub_rel - lower / s2 >= cut) & (size > 0)
        print(
            f"    {n_clusters} clusters (median radius {np.median(radius[size > 0]):.2f}, "
            f"rows' median nearest distance {np.sqrt(np.median(d2.min(1))):.2f}): "
            f"not excluded {(alive * size).sum(1).mean() / b:.1%}"
        )
    mean = u.mean(0)
    _, vecs = np.linalg.eigh(np.cov((u - mean).T))
    vecs = vecs[:, ::-1]
    for k in (8, 18):
        proj, rest = vecs[:, :k], vecs[:, k:]

        def lift(a, proj=proj, rest=rest):
            return np.c_[(a - mean) @ proj, np.linalg.norm((a - mean) @ rest, axis=1)]

        lower = sq_dist(lift(xs), lift(u))
        alive = log_a[None] - lower / s2 - top >= cut
        print(f"    top {k} principal axes + residual norm: not excluded {alive.mean():.1%}")


if __name__ == "__main__":
    main()


def draw_stages(est: LSCDE, X: np.ndarray, repeats: int = 5) -> dict[str, float]:
    """CPU seconds per 1,000 rows of each stage of the exact sampler on queries ``X``.

    A replica, stage by stage, of ``density._sampling._draw_centres`` (same chunks, same
    operations): the float32 product ``[x, |x|^2, 1] C``; the clamp to the smallest normal
    float32 exponent, ``exp`` and the padding's zeros; the block sums and their cumulative
    sum; the block search and the gather of each row's block; the search inside the block.
    Also ``np.multiply`` over the same weights, a pass at memory speed, for scale.
    """
    from statrl_drake.density import _sampling as L

    xs = ((X - est.x_mean_) / est.x_scale_).astype(np.float64)
    coef, n_real = est.sample_coef_, est.active_.size
    n, width = xs.shape[0], coef.shape[1]
    nb = width // L._BLOCK
    xa = np.empty((n, coef.shape[0]), dtype=np.float32)
    xa[:, :-2], xa[:, -2], xa[:, -1] = xs, (xs**2).sum(1), 1.0
    chunk = max(1, min(n, L._CHUNK_ELEMENTS // width))
    buf = np.empty((chunk, width), dtype=np.float32)
    ones = np.ones(L._BLOCK, dtype=np.float32)
    u = np.random.default_rng(0).random(n)
    names = ("product", "clamp + exp", "block sums", "block search + gather", "inner search",
             "one multiply pass (scale)")  # fmt: skip
    spent = dict.fromkeys(names, 0.0)
    clock = time.process_time
    for _ in range(repeats):
        for start in range(0, n, chunk):
            stop = min(n, start + chunk)
            m = stop - start
            w = buf[:m]
            t0 = clock()
            np.matmul(xa[start:stop], coef, out=w)
            t1 = clock()
            np.maximum(w, L._LOG_TINY32, out=w)
            np.exp(w, out=w)
            w[:, n_real:] = 0.0
            t2 = clock()
            blocks = w.reshape(m, nb, L._BLOCK)
            cdf = np.cumsum(blocks @ ones, axis=1, dtype=np.float64)
            t3 = clock()
            target = u[start:stop] * cdf[:, -1]
            blk = np.minimum((cdf < target[:, None]).sum(1), nb - 1)
            rows = np.arange(m)
            below = np.where(blk > 0, cdf[rows, blk - 1], 0.0)
            inner = blocks[rows, blk]
            t4 = clock()
            L._inverse_cdf(inner, target - below)
            t5 = clock()
            np.multiply(w, np.float32(1.0), out=w)
            t6 = clock()
            for name, dt in zip(names, np.diff([t0, t1, t2, t3, t4, t5, t6]), strict=True):
                spent[name] += dt
    return {k: v / repeats / n * 1000 for k, v in spent.items()}
