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
    args = parser.parse_args()

    from statrl_drake.experiments.bench.bench_mpgpe_sampling import naive_sample

    from statrl_drake.density import LSCDE
    from statrl_drake.drake import make_env
    from statrl_drake.drake.humanoid import RandomTargetPolicy
    from statrl_drake.drake.model_rollout import ModelDiagram
    from statrl_drake.model_based import collect_transitions
    from statrl_drake.policies import GaussianPrior
    from statrl_drake.rollout import FunctionSampler
    from statrl_drake.search.pgpe import pgpe_gradient

    print(f"uptime: {os.getloadavg()}  BLAS threads: {args.threads}")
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
        if not args.skip_naive:

            class Naive:
                def __init__(self, m):
                    self.m = m

                def sample(self, X, rng):
                    return naive_sample(self.m, X, rng)

            naive_sim = env.model_env(Naive(model))
            t = time.perf_counter()
            update(naive_sim)
            print(f"the same update with the naive sampler: {time.perf_counter() - t:.2f} s wall")


if __name__ == "__main__":
    main()
