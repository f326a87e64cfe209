"""PGPE: the cost of an IW-PGPE-OB update at the humanoid's size, and the LQ peer benchmark.

Run ``python -m statrl_drake.experiments.bench.bench_pgpe``. Two parts:

1. **Update cost** (§9.3.3.3). The 9-joint CB-i reaching task has an 18-dimensional state and
   9 actions, so the linear policy ``a = Theta^T s`` has ``B = 18 x 9 = 162`` parameters;
   the book collects ``N = 3`` episodes per iteration and IW-PGPE-OB reuses every past
   sample. After 400 iterations an update weights and averages 1,200 samples of 162
   parameters. We run :func:`~statrl_drake.search.pgpe.pgpe` for 400 iterations on an env
   whose rollout costs nothing (returns a smooth function of ``theta`` plus noise, so the
   prior moves and the weights are not trivial) and report the wall time of the updates
   near iteration 400 with all samples reused (IW, truncated IW, NIW), next to the time
   Drake needs to simulate the 3 episodes of one iteration (``DrakeEnv("cartpole")``, 3 x 100
   control steps, the cheapest Drake task here: the humanoid costs more, so the ratio is
   an upper bound).
2. **LQ peer**. ``x' = x + u``, ``x_1 = 10``, ``r = -(0.9 x^2 + 0.1 u^2)``,
   ``gamma = 0.9``, ``T = 20`` (:func:`~statrl_drake.envs.lq.peer_benchmark_lq`), policy
   ``u = w x``, prior ``N(0, 1)``, ``N = 100`` episodes per update; Riccati optimum
   ``w* = -0.899``, ``J* = -98.99``. PGPE-OB with the normalised step runs 50 updates; we
   report after how many the exact expected return of its prior, ``J(eta, tau)``, is first
   within 1% of ``J*``, where it ends, how much ``eta`` still moves over the last 10
   updates, and the time per update (rollout included, and the estimator alone).
   For comparison with MushroomRL's plain SGD (``bench_pgpe_mushroom.py``) the same run with
   ``step="plain"`` and ``eps = 1e-3`` is reported too.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from statrl_drake.data import Episodes
from statrl_drake.envs.lq import LinearStateFeatures, peer_benchmark_lq
from statrl_drake.policies import DeterministicLinearPolicy, GaussianPrior, UniformPolicy
from statrl_drake.search.pgpe import pgpe

STATE_DIM, ACTION_DIM = 18, 9
B = STATE_DIM * ACTION_DIM


class FreeEnv:
    """A rollout that costs (almost) nothing: ``R(theta) = -||theta - theta*||^2 / B + noise``.

    One step per episode; only ``returns`` and ``policy_params`` matter to PGPE.
    """

    def __init__(self, b: int, seed: int = 0) -> None:
        self.target = np.random.default_rng(seed).normal(size=b)

    def rollout(
        self, policy, n_episodes, horizon, rng, *, initial_states=None, param_sampler=None
    ) -> Episodes:
        thetas = param_sampler.sample(n_episodes, rng)
        r = -np.mean((thetas - self.target) ** 2, axis=1) + 0.01 * rng.normal(size=n_episodes)
        return Episodes(
            np.zeros((n_episodes, 2, 1)),
            np.zeros((n_episodes, 1, 1)),
            r[:, None],
            policy_params=thetas,
        )


def update_cost(n_iterations: int, n_episodes: int, last: int) -> dict:
    """Seconds per update near the end of a run that reuses all samples, per variant."""
    env = FreeEnv(B)
    policy = DeterministicLinearPolicy(LinearStateFeatures(STATE_DIM), ACTION_DIM)
    rollout = []
    for _ in range(50):
        t0 = time.perf_counter()
        env.rollout(
            policy,
            n_episodes,
            1,
            np.random.default_rng(0),
            param_sampler=GaussianPrior(np.zeros(B)),
        )
        rollout.append(time.perf_counter() - t0)
    out = {"free_rollout": float(np.median(rollout))}
    variants = {
        "IW-PGPE-OB, reuse all": dict(reuse="all", importance=True),
        "truncated IW-PGPE-OB (c = 2), reuse all": dict(reuse="all", importance=True, truncate=2.0),
        "NIW-PGPE-OB, reuse all": dict(reuse="all", importance=False),
        "PGPE-OB, no reuse": dict(reuse=None),
    }
    for name, kwargs in variants.items():
        stamps = []
        result = pgpe(
            env,
            policy,
            GaussianPrior(np.random.default_rng(1).normal(size=B), 1.0),
            n_iterations=n_iterations,
            n_episodes=n_episodes,
            horizon=1,
            gamma=0.9,
            learning_rate=0.05,
            rng=np.random.default_rng(2),
            callback=lambda step, stamps=stamps: stamps.append(time.perf_counter()),
            **kwargs,
        )
        per_iteration = np.diff(stamps)[-last:]
        out[name] = {
            "seconds": float(np.median(per_iteration)),
            "samples": int(result.n_samples[-1]),
            "ess": float(result.effective_sample_sizes[-1]),
            "max_log_weight": float(result.max_log_weights[-1]),
        }
    return out


def drake_rollout_seconds(n_episodes: int, horizon: int, repeats: int) -> float:
    from statrl_drake.drake import DrakeEnv

    env = DrakeEnv("cartpole")
    policy = UniformPolicy(3)
    env.rollout(policy, 1, 2, np.random.default_rng(0))  # build the diagram once
    times = []
    for r in range(repeats):
        t0 = time.perf_counter()
        env.rollout(policy, n_episodes, horizon, np.random.default_rng(r))
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def lq_peer(learning_rate: float, step: str, n_iterations: int, seed: int) -> dict:
    """One PGPE-OB run on the LQ peer task, judged by the exact ``J(eta, tau)`` per iteration."""
    env = peer_benchmark_lq()
    w_star = env.riccati_gain()
    j_star = float(env.expected_return(w_star, 0.0, 20))
    policy = DeterministicLinearPolicy(LinearStateFeatures())
    t0 = time.perf_counter()
    try:
        result = pgpe(
            env,
            policy,
            GaussianPrior([0.0], 1.0),
            n_iterations=n_iterations,
            n_episodes=100,
            horizon=20,
            gamma=0.9,
            learning_rate=learning_rate,
            step=step,
            baseline="optimal",
            rng=np.random.default_rng(seed),
        )
    except (FloatingPointError, ValueError) as err:
        return {"failed": f"{type(err).__name__}: {err}"}
    total = time.perf_counter() - t0
    eta, tau = result.params[:, 0], result.params[:, 1]
    j = env.expected_return_prior(eta, tau, 20)
    close = np.abs(j - j_star) <= 0.01 * abs(j_star)
    return {
        "iterations": int(np.argmax(close)) if close.any() else None,
        "seconds_per_update": total / result.n_iterations,
        "final": (float(eta[-1]), float(tau[-1])),
        "J_prior": float(j[-1]),
        "J_mean_policy": float(env.expected_return(eta[-1], 0.0, 20)),
        "eta_spread_last10": float(np.std(eta[-10:])),
        "J_star": j_star,
        "w_star": w_star,
        "resets": int(result.resets.sum()),
    }


def lq_update_only(repeats: int) -> float:
    """Seconds of the estimator + step alone on one batch of 100 LQ episodes."""
    from statrl_drake.search.pgpe import pgpe_gradient

    env = peer_benchmark_lq()
    prior = GaussianPrior([0.0], 1.0)
    policy = DeterministicLinearPolicy(LinearStateFeatures())
    ep = env.rollout(policy, 100, 20, np.random.default_rng(0), param_sampler=prior)
    returns, thetas = ep.returns(0.9), ep.policy_params
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        pgpe_gradient(returns, thetas, prior, "optimal")
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=400)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=5, help="LQ runs (seeds) to average")
    parser.add_argument("--lq-iterations", type=int, default=50, help="updates per LQ run")
    parser.add_argument("--no-drake", action="store_true", help="skip the Drake reference")
    args = parser.parse_args(argv)

    print(
        f"1. One update at the humanoid's size: B = {STATE_DIM} x {ACTION_DIM} = {B} "
        f"parameters, N = {args.episodes} episodes per iteration, iteration {args.iterations}"
    )
    cost = update_cost(args.iterations, args.episodes, last=20)
    for name, cell in cost.items():
        if name == "free_rollout":
            continue
        print(
            f"   {name:42s} {cell['seconds'] * 1e3:7.3f} ms  over {cell['samples']:5d} samples "
            f"(ESS {cell['ess']:7.1f}, max log w {cell['max_log_weight']:8.2f})"
        )
    print(f"   (of which the free rollout: {cost['free_rollout'] * 1e3:.3f} ms)")
    if not args.no_drake:
        sim = drake_rollout_seconds(args.episodes, 100, repeats=5)
        iw = cost["IW-PGPE-OB, reuse all"]["seconds"]
        print(
            f"   Drake cart-pole, {args.episodes} episodes x 100 control steps: "
            f"{sim * 1e3:.1f} ms; the IW-PGPE-OB update is {100 * iw / sim:.2f}% of that"
        )

    print(
        "\n2. LQ peer: x' = x + u, x_1 = 10, r = -(0.9 x^2 + 0.1 u^2), gamma 0.9, T 20, "
        "N 100, prior N(0, 1)"
    )
    print(f"   estimator alone on 100 episodes: {lq_update_only(200) * 1e6:.1f} us")
    settings = [
        ("PGPE-OB, normalised step eps = 0.1", 0.1, "normalized"),
        ("PGPE-OB, normalised step eps = 0.05", 0.05, "normalized"),
        ("PGPE-OB, plain SGD eps = 1e-3", 1e-3, "plain"),
    ]
    for label, lr, step in settings:
        runs = [lq_peer(lr, step, args.lq_iterations, seed) for seed in range(args.seeds)]
        failed = [r for r in runs if "failed" in r]
        if failed:
            example = failed[0]["failed"][:90]
            print(f"   {label}: {len(failed)}/{len(runs)} runs failed, e.g. {example}")
            continue
        its = [r["iterations"] for r in runs]
        reached = [i for i in its if i is not None]
        mean_its = np.mean(reached) if reached else float("nan")
        ms = np.mean([r["seconds_per_update"] for r in runs]) * 1e3
        spread = np.mean([r["eta_spread_last10"] for r in runs])
        print(
            f"   {label}: within 1% of J* = {runs[0]['J_star']:.2f} after {mean_its:.1f} "
            f"iterations (runs: {its}), {ms:.2f} ms per update incl. rollout"
        )
        print(
            f"      final J(eta, tau) {np.mean([r['J_prior'] for r in runs]):.2f}, "
            f"J(eta) {np.mean([r['J_mean_policy'] for r in runs]):.2f}, "
            f"eta {np.mean([r['final'][0] for r in runs]):.3f} (w* = {runs[0]['w_star']:.3f}), "
            f"tau {np.mean([r['final'][1] for r in runs]):.3f}, "
            f"tau resets {sum(r['resets'] for r in runs)}, "
            f"std of eta over the last 10 updates {spread:.3f}"
        )


if __name__ == "__main__":
    main()
