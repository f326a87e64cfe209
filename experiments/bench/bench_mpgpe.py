"""One M-PGPE update on the 9-joint humanoid's learned model, end to end (§10.3.2.3).

Run ``python -m statrl_drake.experiments.bench.bench_mpgpe [--trajectories N --fit-samples M]
[--rollout numpy|drake|both] [--artificial K]``.

Real data: ``N`` random trajectories (default 1,000, the book's budget; ``T = 100``) of the
noisy 9-joint task by the random scheme of §10.3.2.2, of which ``M`` (default 5,000)
transitions are used to fit LSCDE with 5,000 centres (``(sigma, lam)`` from ``--sigma`` and
``--lam``, or chosen by 5-fold CV on 2,000 transitions with 500 centres, then fixed; the
cost of the full CV is :mod:`bench_lscde`'s). Then
one M-PGPE update as :func:`statrl_drake.model_based.m_pgpe` makes it: 1,000 artificial
trajectories for the gradient and 1,000 for the baseline, 100 steps each, through the
task's :meth:`~statrl_drake.drake.humanoid.HumanoidReach.model_env` (model draws, policy,
reward), and the PGPE-OB gradient. Target: under 2 s on this 2-core machine.
``--rollout`` picks the path of the artificial rollouts: ``numpy`` (:class:`ModelEnv`),
``drake`` (:class:`~statrl_drake.drake.model_rollout.ModelDiagram`, the model as a
stochastic Drake plant in a loop with the batched policy system, what ``m_pgpe(...,
rollout="drake")`` runs; target: within 1.2x of the numpy path) or ``both`` (default),
which also checks that both paths give the same gradient bit for bit. ``--artificial``
sets the trajectories per batch (default 1,000). Also printed:
the centres left after pruning, the split between model draws and the rest, and the naive
sampler's figure (:func:`statrl_drake.experiments.bench.bench_mpgpe_sampling.naive_sample`) for the
same
update. Wall and CPU seconds; the machine is shared (check ``uptime``).

Then the exact sampler against the truncated one (``LSCDE(sampler="truncated",
sampler_tol=--tol)``) on the same fitted model and the same update (numpy rollouts, the
same seeds), alternating, ``--repeats`` times each, CPU time with the BLAS threads stated:
the ratio (target: >= 5x), the split of the exact update into the model draws and the
float32 matrix product inside them (the floor of any sampler that computes every weight),
and on every 100th query row of the update: the bound on the dropped mass the sampler
reports, the dropped mass itself (the total variation distance of the truncated
component distribution to the exact one, from the float64 weights), the share of rows
whose pick differs with one seed, and the mean log-likelihood of both samplers' draws
under the exact model. ``--indexes`` adds
:func:`~statrl_drake.experiments.bench.bench_mpgpe_sampling.index_study` on those rows:
what a KD-tree, clusters of centres and principal-axis projections would keep.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from threadpoolctl import threadpool_limits


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trajectories", type=int, default=1000)
    parser.add_argument("--fit-samples", type=int, default=5000)
    parser.add_argument("--centres", type=int, default=5000)
    parser.add_argument("--threads", type=int, default=1, help="BLAS threads (default 1)")
    parser.add_argument("--skip-naive", action="store_true")
    parser.add_argument(
        "--sigma", type=float, help="LSCDE width (standardised); with --lam, skips the CV"
    )
    parser.add_argument("--lam", type=float, help="LSCDE ridge parameter")
    parser.add_argument("--rollout", choices=("numpy", "drake", "both"), default="both")
    parser.add_argument(
        "--artificial", type=int, default=1000, help="artificial trajectories per batch"
    )
    parser.add_argument("--tol", type=float, default=1e-4, help="truncated sampler_tol")
    parser.add_argument("--repeats", type=int, default=2, help="updates per sampler")
    parser.add_argument("--indexes", action="store_true", help="also run index_study")
    parser.add_argument("--skip-paths", action="store_true", help="only the sampler part")
    args = parser.parse_args()

    from statrl_drake.experiments.bench.bench_mpgpe_sampling import index_study, naive_sample

    from statrl_drake.density import LSCDE
    from statrl_drake.drake import make_env
    from statrl_drake.drake.humanoid import RandomTargetPolicy
    from statrl_drake.drake.model_rollout import ModelDiagram
    from statrl_drake.model_based import collect_transitions
    from statrl_drake.policies import GaussianPrior
    from statrl_drake.rollout import FunctionSampler
    from statrl_drake.search.pgpe import pgpe_gradient

    print(f"load average: {os.getloadavg()}  BLAS threads: {args.threads}")
    env = make_env("humanoid_9dof_noisy")
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    real = env.rollout(
        RandomTargetPolicy(env),
        args.trajectories,
        100,
        rng,
        initial_state_sampler=FunctionSampler(env.sample_uniform_state),
    )
    print(f"real random trajectories: {args.trajectories} in {time.perf_counter() - t:.1f} s")
    X, Y = collect_transitions(real)
    keep = rng.choice(len(X), size=min(args.fit_samples, len(X)), replace=False)
    X, Y = X[keep], Y[keep]

    with threadpool_limits(args.threads):
        sigma, lam = args.sigma, args.lam
        if sigma is None or lam is None:
            t = time.perf_counter()
            sub = rng.choice(len(X), size=min(2000, len(X)), replace=False)
            cv = LSCDE(n_centers=500, random_state=0).fit(X[sub], Y[sub])
            sigma, lam = cv.sigma_, cv.lam_
            print(
                f"CV on {len(sub)} transitions, 500 centres: sigma {sigma:.3g}, lam {lam:.3g} "
                f"({time.perf_counter() - t:.1f} s)"
            )
        t = time.perf_counter()
        model = LSCDE(n_centers=args.centres, sigma=sigma, lam=lam, random_state=0).fit(X, Y)
        active = int(np.count_nonzero(model.alpha_))
        print(
            f"fit {len(X)} x {args.centres} centres at fixed (sigma, lam): "
            f"{time.perf_counter() - t:.1f} s; centres with alpha > 0: {active}"
        )

        policy = env.linear_policy()
        prior = GaussianPrior(np.random.default_rng(1).standard_normal(policy.n_params), 1.0)
        sim = env.model_env(model)

        k = args.artificial

        def update(sim_env) -> np.ndarray:
            r = np.random.default_rng(2)
            grad_batch = sim_env.rollout(policy, k, 100, r, param_sampler=prior.copy())
            base_batch = sim_env.rollout(policy, k, 100, r, param_sampler=prior.copy())
            xi = pgpe_gradient(
                base_batch.returns(0.9), base_batch.policy_params, prior, "optimal"
            ).baseline
            return pgpe_gradient(grad_batch.returns(0.9), grad_batch.policy_params, prior, xi).grad

        class Timed:
            """The model, timing its draws."""

            def __init__(self, m):
                self.m, self.seconds = m, 0.0

            def sample(self, X, rng):
                start = time.perf_counter()
                out = self.m.sample(X, rng)
                self.seconds += time.perf_counter() - start
                return out

        paths = ("numpy", "drake") if args.rollout == "both" else (args.rollout,)
        if args.skip_paths:
            paths = ()
        grads, walls = {}, {}
        for path in paths:
            timed = Timed(model)
            sim = env.model_env(timed)
            runner = sim if path == "numpy" else ModelDiagram(sim)
            update(runner)  # warm-up (caches; the Drake path builds its diagram here, once)
            timed.seconds = 0.0
            wall, cpu = time.perf_counter(), time.process_time()
            grads[path] = update(runner)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            walls[path] = wall
            print(
                f"one M-PGPE update, {path} rollouts (2 x {k} x 100 artificial steps): "
                f"{wall:.2f} s wall, {cpu:.2f} s CPU (target < 2 s); model draws "
                f"{timed.seconds:.2f} s, policy, reward, bookkeeping and gradient "
                f"{wall - timed.seconds:.2f} s"
            )
        compare_samplers(env, model, update, args, index_study)
        if len(paths) == 2:
            same = np.array_equal(grads["numpy"], grads["drake"])
            print(
                f"drake / numpy: {walls['drake'] / walls['numpy']:.2f}x (target <= 1.2x); "
                f"same gradient bit for bit: {same}"
            )
        # The same number of draws on queries from the data (200 calls of 1,000 rows): far
        # from all centres a row's float32 weights underflow and are redone in float64.
        q = np.concatenate(
            [real.states[:10, :-1].reshape(-1, 18)[:1000], real.actions[:10].reshape(-1, 9)[:1000]],
            axis=1,
        )
        r = np.random.default_rng(3)
        t = time.perf_counter()
        for _ in range(200):
            model.sample(q, r)
        print(
            f"  the same 200 x 1000 draws on queries from the data: {time.perf_counter() - t:.2f} s"
        )
        if not args.skip_naive and not args.skip_paths:

            class Naive:
                def __init__(self, m):
                    self.m = m

                def sample(self, X, rng):
                    return naive_sample(self.m, X, rng)

            naive_sim = env.model_env(Naive(model))
            t = time.perf_counter()
            update(naive_sim)
            print(f"the same update with the naive sampler: {time.perf_counter() - t:.2f} s wall")


def compare_samplers(env, model, update, args, index_study) -> None:
    """The exact and the truncated sampler on the same model and update (module docstring)."""
    import copy

    from threadpoolctl import threadpool_info

    exact = copy.deepcopy(model)
    exact.sampler = "exact"
    trunc = copy.deepcopy(model)
    trunc.sampler, trunc.sampler_tol = "truncated", args.tol

    class Timed:
        """A model timing its draws and keeping every ``stride``-th query row."""

        def __init__(self, m, stride=100):
            self.m, self.stride, self.seconds, self.rows = m, stride, 0.0, []

        def sample(self, X, rng):
            self.rows.append(np.array(X[:: self.stride]))
            start = time.process_time()
            out = self.m.sample(X, rng)
            self.seconds += time.process_time() - start
            return out

    blas = [(d["internal_api"], d["num_threads"]) for d in threadpool_info()]
    cpu = {"exact": [], "truncated": []}
    draws = {"exact": [], "truncated": []}
    timed = {}
    for _ in range(args.repeats):
        for name, m in (("exact", exact), ("truncated", trunc)):
            timed[name] = Timed(m)
            sim = env.model_env(timed[name])
            start = time.process_time()
            update(sim)
            cpu[name].append(time.process_time() - start)
            draws[name].append(timed[name].seconds)
    t_e, t_t = min(cpu["exact"]), min(cpu["truncated"])
    k = args.artificial
    print(
        f"exact vs truncated sampler (tol {args.tol:g}), one update of 2 x {k} x 100 steps, "
        f"numpy rollouts, BLAS {blas}, load average {os.getloadavg()[0]:.1f}; CPU s of "
        f"{args.repeats} alternating runs each:"
    )
    print(f"  exact     {np.round(cpu['exact'], 2)} (model draws {np.round(draws['exact'], 2)})")
    print(
        f"  truncated {np.round(cpu['truncated'], 2)} (model draws "
        f"{np.round(draws['truncated'], 2)})"
    )
    print(
        f"  ratio (best of each): {t_e / t_t:.2f}x (target >= 5x: "
        f"{'met' if t_e / t_t >= 5 else 'NOT met'})"
    )
    rows = np.concatenate(timed["exact"].rows)
    calls = len(timed["exact"].rows)
    # the floor inside the exact draws: the float32 weight product of every call
    xs = (rows - model.x_mean_) / model.x_scale_
    xa = np.c_[xs, (xs**2).sum(1), np.ones(len(xs))].astype(np.float32)
    per_call = k  # every call draws one row per trajectory
    big = np.tile(xa, (per_call // len(xa) + 1, 1))[:per_call]
    start = time.process_time()
    for _ in range(5):
        big @ model.sample_coef_
    gemm = (time.process_time() - start) / 5 * calls
    print(
        f"  of the exact update: model draws {min(draws['exact']):.2f} s, of which the float32 "
        f"weight product alone ~{gemm:.2f} s ({calls} calls of {per_call} rows); the rest of "
        f"the update {t_e - min(draws['exact']):.2f} s. A sampler that computes every weight "
        f"cannot beat {t_e / (t_e - min(draws['exact']) + gemm):.1f}x."
    )
    from statrl_drake.experiments.bench.bench_mpgpe_sampling import draw_stages

    stages = draw_stages(model, rows)
    total = sum(v for k, v in stages.items() if not k.startswith("one multiply"))
    print(
        "  the exact sampler stage by stage (a replica of its chunks, on those rows), ms CPU "
        "per 1,000 rows: "
        + ", ".join(f"{k} {1e3 * v:.2f}" for k, v in stages.items())
        + f"; the stages sum to {1e3 * total:.2f}"
    )
    # accuracy on every 100th query row of the update
    z = model._log_weights(rows)
    p = np.exp(z)
    cut = z.max(1, keepdims=True) + np.log(args.tol / model.active_.size)
    dropped = np.where(z < cut, p, 0.0).sum(1)
    pick_e, _ = exact.sample_components(rows, 11)
    pick_t, bound = trunc.sample_components(rows, 11)
    ll = {}
    for name, m in (("exact", exact), ("truncated", trunc)):
        ll[name] = [model.log_density(rows, m.sample(rows, seed)).mean() for seed in range(5)]
    print(
        f"  on {len(rows)} query rows of the update (every {timed['exact'].stride}th): dropped "
        f"mass = TV to the exact components max {dropped.max():.1e}, mean {dropped.mean():.1e}; "
        f"the sampler's bound max {bound.max():.1e}, mean {bound.mean():.1e}; picks differing "
        f"with one seed {np.mean(pick_e != pick_t):.2%}"
    )
    print(
        "  mean log-likelihood of the draws under the exact model (5 seeds, same seeds for "
        f"both): exact {np.mean(ll['exact']):.4f} +- {np.std(ll['exact']):.4f}, truncated "
        f"{np.mean(ll['truncated']):.4f} +- {np.std(ll['truncated']):.4f}"
    )
    if args.indexes:
        per_1000 = min(draws["exact"]) / (calls * k) * 1e6
        print(f"  exact sampler: {per_1000:.0f} ms CPU per 1,000 rows")
        index_study(model, rows, args.tol)


if __name__ == "__main__":
    main()
