"""The peer for ``bench_pgpe``: MushroomRL 1.10's PGPE on the same 1-D LQ task.

MushroomRL is not a dependency of this project; run this in a separate environment::

    python -m venv /tmp/mushroom-venv
    /tmp/mushroom-venv/bin/pip install torch==2.13.0 "mushroom-rl==1.10.*"
    /tmp/mushroom-venv/bin/python experiments/bench/bench_pgpe_mushroom.py

The task is ``bench_pgpe``'s: ``LQR.generate(dimensions=1, horizon=20, gamma=0.9,
initial_state=[10])`` is ``x' = x + u``, ``r = -(0.9 x^2 + 0.1 u^2)`` (MushroomRL's default
``eps = 0.1``), a ``DeterministicPolicy`` over a ``LinearApproximator`` (``u = w x``), a
``GaussianDiagonalDistribution`` prior ``N(0, 1)``, and ``N = 100`` episodes per update
(``core.learn(n_episodes=100, n_episodes_per_fit=100)``). Three optimisers:

- ``SGDOptimizer(lr=1e-3)``: the plain step;
- ``AdaptiveOptimizer(eps)``: the fixed-size step ``sqrt(eps) g / ||g||``; ``eps = 0.01`` and
  ``0.0025`` are the step lengths 0.1 and 0.05 of our normalised step.

Each run is judged like ours, by the exact expected return ``J(eta, |tau|)`` of its prior
(computed here by Gauss-Hermite quadrature, exact for this polynomial; the sign of ``tau``
does not change the distribution), and the script counts the updates after which the
standard deviation is negative (MushroomRL has no rule against it) and how much ``eta``
still moves over the last 10 updates. Note MushroomRL's baseline is per parameter (one
``xi`` per component of ``rho``), not the book's scalar one (§9.2.2).

Two paths for each optimiser: MushroomRL's documented default, ``Core.learn`` stepping the
environment and the agent sample by sample; and its fastest documented one without the core
loop, the update ``PGPE._update(Jep, theta)`` (what ``fit`` calls) on the parameters drawn by
the distribution (``distribution.sample()``, 100 calls) and their returns computed in closed
form in one numpy expression (the LQ task is deterministic, so these are exactly the returns
``Core.learn`` would collect). For that path the time of ``_update`` alone (the estimator and
the step) is reported too. Measured with MushroomRL 1.10.1 (see ``experiments/bench/README.md``).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

try:
    from mushroom_rl.algorithms.policy_search import PGPE
    from mushroom_rl.approximators import Regressor
    from mushroom_rl.approximators.parametric import LinearApproximator
    from mushroom_rl.core import Core
    from mushroom_rl.distributions import GaussianDiagonalDistribution
    from mushroom_rl.environments import LQR
    from mushroom_rl.policy import DeterministicPolicy
    from mushroom_rl.utils.optimizers import AdaptiveOptimizer, SGDOptimizer
except ImportError as err:  # pragma: no cover - depends on the environment
    sys.exit(
        f"bench_pgpe_mushroom: mushroom_rl is not importable ({err}).\n"
        "It is not a dependency of statrl_drake; install it in a separate venv:\n"
        "  python -m venv /tmp/mushroom-venv\n"
        '  /tmp/mushroom-venv/bin/pip install torch==2.13.0 "mushroom-rl==1.10.*"\n'
        "  /tmp/mushroom-venv/bin/python experiments/bench/bench_pgpe_mushroom.py"
    )

HORIZON, GAMMA, X0, Q, R = 20, 0.9, 10.0, 0.9, 0.1


def expected_return(w: np.ndarray) -> np.ndarray:
    """``J(w) = -sum_t gamma^t (Q + R w^2) (1 + w)^(2t) x_0^2`` of ``u = w x``."""
    w = np.asarray(w, dtype=float)
    t = np.arange(HORIZON).reshape((-1,) + (1,) * w.ndim)
    return -np.sum(GAMMA**t * (Q + R * w * w) * (1.0 + w) ** (2 * t), axis=0) * X0**2


def expected_return_prior(eta: float, tau: float) -> float:
    """``E_{w ~ N(eta, tau^2)} J(w)``: Gauss-Hermite with 30 nodes (exact, degree 2T = 40)."""
    z, weights = np.polynomial.hermite_e.hermegauss(30)
    return float(expected_return(eta + abs(tau) * z) @ weights / np.sqrt(2.0 * np.pi))


def riccati_gain() -> float:
    b = R - GAMMA * Q - GAMMA * R
    p = (-b + np.sqrt(b * b + 4.0 * GAMMA * Q * R)) / (2.0 * GAMMA)
    return float(-GAMMA * p / (R + GAMMA * p))


def run(optimizer, n_iterations: int, seed: int, direct: bool = False) -> dict:
    np.random.seed(seed)  # noqa: NPY002 - MushroomRL draws from numpy's global generator
    mdp = LQR.generate(dimensions=1, horizon=HORIZON, gamma=GAMMA, initial_state=np.array([X0]))
    approximator = Regressor(
        LinearApproximator,
        input_shape=mdp.info.observation_space.shape,
        output_shape=mdp.info.action_space.shape,
    )
    policy = DeterministicPolicy(mu=approximator)
    distribution = GaussianDiagonalDistribution(
        mu=np.zeros(policy.weights_size), std=np.ones(policy.weights_size)
    )
    agent = PGPE(mdp.info, distribution, policy, optimizer)
    core = Core(agent, mdp)
    history, seconds, update_seconds = [distribution.get_parameters().copy()], [], []
    cpu_seconds, update_cpu = [], []
    try:
        for _ in range(n_iterations):
            t0, c0 = time.perf_counter(), time.process_time()
            if direct:
                theta = np.array([distribution.sample() for _ in range(100)])
                jep = expected_return(theta[:, 0])
                t1, c1 = time.perf_counter(), time.process_time()
                agent._update(jep, theta)
                update_seconds.append(time.perf_counter() - t1)
                update_cpu.append(time.process_time() - c1)
            else:
                core.learn(n_episodes=100, n_episodes_per_fit=100, quiet=True)
            seconds.append(time.perf_counter() - t0)
            cpu_seconds.append(time.process_time() - c0)
            history.append(distribution.get_parameters().copy())
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as err:
        last = history[-1]
        return {"failed": f"{type(err).__name__}: {err}", "after": len(seconds), "last": last}
    params = np.array(history)
    j_star = float(expected_return(riccati_gain()))
    j = np.array([expected_return_prior(e, t) for e, t in params])
    close = np.abs(j - j_star) <= 0.01 * abs(j_star)
    return {
        "iterations": int(np.argmax(close)) if close.any() else None,
        "seconds_per_update": float(np.mean(seconds)),
        "update_only": float(np.mean(update_seconds)) if update_seconds else float("nan"),
        "cpu_per_update": float(np.mean(cpu_seconds)),
        "update_only_cpu": float(np.mean(update_cpu)) if update_cpu else float("nan"),
        "final": params[-1],
        "J_prior": float(j[-1]),
        "negative_std_updates": int(np.sum(params[1:, 1] < 0)),
        "eta_spread_last10": float(np.std(params[-10:, 0])),
        "J_star": j_star,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=50)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args(argv)
    import mushroom_rl

    print(
        f"MushroomRL {mushroom_rl.__version__} PGPE, LQ x' = x + u, x_1 = {X0}, "
        f"r = -({Q} x^2 + {R} u^2), gamma {GAMMA}, T {HORIZON}, N 100, prior N(0, 1); "
        f"w* = {riccati_gain():.4f}, J* = {expected_return(riccati_gain()):.2f}"
    )
    settings = [
        ("SGDOptimizer(lr=1e-3)", lambda: SGDOptimizer(lr=1e-3)),
        ("AdaptiveOptimizer(eps=0.01)   [step 0.1]", lambda: AdaptiveOptimizer(eps=0.01)),
        ("AdaptiveOptimizer(eps=0.0025) [step 0.05]", lambda: AdaptiveOptimizer(eps=0.0025)),
    ]
    paths = [(label + " " + tag, make, direct) for label, make in settings
             for tag, direct in (("[Core.learn]", False), ("[no core loop]", True))]  # fmt: skip
    for label, make, direct in paths:
        runs = [run(make(), args.iterations, seed, direct) for seed in range(args.seeds)]
        failed = [r for r in runs if "failed" in r]
        if failed:
            f = failed[0]
            print(
                f"  {label}: {len(failed)}/{len(runs)} runs failed, e.g. after {f['after']} "
                f"updates, params {f['last']}: {f['failed'][:80]}"
            )
            if len(failed) == len(runs):
                continue
        ok = [r for r in runs if "failed" not in r]
        its = [r["iterations"] for r in ok]
        reached = [i for i in its if i is not None]
        mean_its = np.mean(reached) if reached else float("nan")
        spread = np.mean([r["eta_spread_last10"] for r in ok])
        print(
            f"  {label}: within 1% of J* after {mean_its:.1f} updates (runs: {its}), "
            f"{np.mean([r['seconds_per_update'] for r in ok]) * 1e3:.2f} ms per update (CPU "
            f"{np.mean([r['cpu_per_update'] for r in ok]) * 1e3:.2f} ms)"
            + (f"; _update alone {np.mean([r['update_only'] for r in ok]) * 1e3:.2f} ms (CPU "
               f"{np.mean([r['update_only_cpu'] for r in ok]) * 1e3:.2f} ms)" if direct else "")
        )  # fmt: skip
        print(
            f"     final J(eta, |tau|) {np.mean([r['J_prior'] for r in ok]):.2f}, "
            f"eta {np.mean([r['final'][0] for r in ok]):.3f}, "
            f"tau {np.mean([r['final'][1] for r in ok]):.3f}; updates with tau < 0: "
            f"{sum(r['negative_std_updates'] for r in ok)} of {len(ok) * args.iterations}; "
            f"std of eta over the last 10 updates {spread:.3f}"
        )


if __name__ == "__main__":
    main()
