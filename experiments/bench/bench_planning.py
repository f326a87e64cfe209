"""Receding-horizon CEM on the 2-joint humanoid's learned LSCDE model: decisions per second.

Run ``python -m statrl_drake.experiments.bench.bench_planning [--budget N] [--decisions D]
[--population P] [--horizon H] [--iterations I] [--sigma S --lam L]``.

Real data: ``N`` random trajectories (default 50, Figure 10.9's budget; ``T = 100``) of
the noisy 2-joint task, targets within 60 degrees (``planning_reach``'s default), and
LSCDE with 500 centres fitted to their transitions (``(sigma, lam)`` by 5-fold CV unless
both ``--sigma`` and ``--lam`` are given). Then ``D`` decisions (default 20) of CEM with
population 500, horizon 10, 3 iterations and one model sample per candidate (15,000
model steps a decision), from states of the real budget, warm-started as a
receding-horizon controller is:

- ``numpy``: the model as :class:`~statrl_drake.model_based.ModelEnv`
  (:class:`~statrl_drake.planning.ModelEnvReturns`);
- ``drake``: the model as the stochastic Drake plant
  (:class:`~statrl_drake.planning.DrakePlantReturns`, one ModelPlant of batch 500 stepped
  by a Simulator), which must give the same plans bit for bit (checked).

Target: 20 decisions per second on the numpy path (real time for the task's 0.05 s
decision period) on this 2-core machine. Prints wall and CPU seconds per decision and the
split between model draws and the rest; the machine is shared (check ``uptime``).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from threadpoolctl import threadpool_limits


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--budget", type=int, default=50)
    parser.add_argument("--decisions", type=int, default=20)
    parser.add_argument("--population", type=int, default=500)
    parser.add_argument("--horizon", type=int, default=10)
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--sigma", type=float, help="LSCDE width; with --lam, skips the CV")
    parser.add_argument("--lam", type=float, help="LSCDE ridge parameter")
    args = parser.parse_args()

    from statrl_drake.experiments import _humanoid10
    from statrl_drake.experiments.planning_reach import Config

    from statrl_drake.density import LSCDE
    from statrl_drake.model_based import collect_transitions
    from statrl_drake.planning import CEMPlanner, DrakePlantReturns, ModelEnvReturns

    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    env = _humanoid10.task_env("humanoid_2dof_noisy")
    config = Config(budget=args.budget)
    real = _humanoid10.collect_random(env, config, np.random.default_rng(0))
    X, Y = collect_transitions(real)
    start = time.perf_counter()
    with threadpool_limits(1):
        model = LSCDE(n_centers=500, sigma=args.sigma, lam=args.lam, random_state=0).fit(X, Y)
    print(
        f"LSCDE fit to {len(X)} transitions, 500 centres ({model.active_.size} active), "
        f"sigma {model.sigma_:.3g}, lam {model.lam_:.3g}: {time.perf_counter() - start:.1f} s"
    )
    planner = CEMPlanner(
        env.action_low, env.action_high, horizon=args.horizon, population=args.population,
        elites=max(1, args.population // 10), iterations=args.iterations, gamma=0.9,
    )  # fmt: skip
    model_env = env.model_env(model)
    states = real.states[:, :-1].reshape(-1, env.observation_dim)
    starts = states[np.random.default_rng(1).choice(len(states), args.decisions)]

    drawn = [0.0]
    original = model.sample

    def timed_sample(x, rng):
        t = time.perf_counter()
        out = original(x, rng)
        drawn[0] += time.perf_counter() - t
        return out

    model.sample = timed_sample
    plans = {}
    for name, returns in (("numpy", ModelEnvReturns(model_env)),
                          ("drake", DrakePlantReturns(model_env, env.control_period))):  # fmt: skip
        rng = np.random.default_rng(2)
        warm, out = None, []
        drawn[0] = 0.0
        with threadpool_limits(1):
            wall, cpu = time.perf_counter(), time.process_time()
            for s in starts:
                plan = planner.plan(returns, s[None, :], rng, init=warm)
                warm = planner.shift(plan.actions)
                out.append(plan.actions)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        plans[name] = np.concatenate(out)
        d = args.decisions
        print(
            f"{name:6s} path: {wall / d * 1e3:7.1f} ms/decision wall ({d / wall:5.1f} "
            f"decisions/s; target 20), {cpu / d * 1e3:7.1f} ms CPU; model draws "
            f"{drawn[0] / wall:.0%} of the wall time"
        )
    same = np.array_equal(plans["numpy"], plans["drake"])
    print(f"numpy and drake plans identical: {same}")
    if not same:
        raise SystemExit("the two paths planned differently")


if __name__ == "__main__":
    main()
