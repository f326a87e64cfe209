"""Receding-horizon CEM on the 2-joint humanoid's learned LSCDE model: CPU per decision,
against the planner of an earlier commit, split into model draws, reward and the planner.

Run ``python -m statrl_drake.experiments.bench.bench_planning [--budget N] [--decisions D]
[--rounds R] [--population P] [--horizon H] [--iterations I] [--sigma S --lam L]
[--baseline COMMIT] [--frozen DIR] [--episode T]``.

Real data: ``N`` random trajectories (default 50, Figure 10.9's budget; ``T = 100``) of
the noisy 2-joint task, targets within 60 degrees (``planning_reach``'s default), and
LSCDE with 500 centres fitted to their transitions (``(sigma, lam)`` by 5-fold CV unless
both ``--sigma`` and ``--lam`` are given). Then ``D`` decisions (default 20) of CEM with
population 500, horizon 10, 3 iterations and one model sample per candidate (15,000
model steps a decision), from states of the real budget, warm-started as a
receding-horizon controller is, on the same model object by:

- ``baseline``: the package's planners as they were at ``COMMIT`` (default ``ba5f65f``,
  before the planners' overhead was cut), loaded from git into a module of their own;
- ``frozen``: the whole package of a frozen copy ``DIR`` of that commit (default
  ``/work/frozen-ba5f65f``; ``none`` skips it), in a subprocess with ``PYTHONPATH=DIR``: its
  own LSCDE fitted to the same transitions with the same ``(sigma, lam)``, its own task
  reward and its own planners, from the same start states and seed (its model draws and
  reward are then the old ones too; its plans are checked against today's);
- ``numpy``: today's planners on the model as a :class:`~statrl_drake.model_based.ModelEnv`
  (:class:`~statrl_drake.planning.ModelEnvReturns`);
- ``drake``: today's planners on the model as the stochastic Drake plant
  (:class:`~statrl_drake.planning.DrakePlantReturns`, one ModelPlant of batch 500 stepped
  by a Simulator).

All three must plan the same, bit for bit (checked). ``R`` rounds (default 3) alternate
baseline and numpy; the speed-up is the median over the rounds of baseline CPU time over
numpy CPU time (one BLAS thread). The split of a decision into model draws (the LSCDE
``sample`` calls), reward (the task's ``r(s, a, s')`` calls) and the planner itself (the
rest: noise, candidates, elite refits, buffers and checks) comes from one more,
instrumented pass of each. Last, the closed loop: one real episode of ``T`` decisions
(default 20, 1 s) of the noisy robot under each planner from the task's start state,
its discounted return (gamma 0.9) beside its CPU time per decision (the same plans give
the same episode).

Target: numpy >= 4x faster per decision than the baseline in the same run. The model
draws bound what the planner can gain: both paths make the same LSCDE ``sample`` calls,
so with a reward and a planner that cost nothing the speed-up would be the baseline's
decision over the draws alone; the script prints that bound beside the measured one.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
import types

import numpy as np
from threadpoolctl import threadpool_limits

BASELINE = "ba5f65f"
"""The commit whose planners are timed as the baseline (before their overhead was cut)."""
FROZEN = "/work/frozen-ba5f65f"
"""A frozen copy of that commit, run whole in a subprocess."""

FROZEN_WORKER = r"""
import sys, time
import numpy as np
from threadpoolctl import threadpool_limits
import statrl_drake
from statrl_drake.experiments import _humanoid10
from statrl_drake.density import LSCDE
from statrl_drake.planning import CEMPlanner, ModelEnvReturns

data = np.load(sys.argv[1])
rounds, out = int(sys.argv[2]), sys.argv[3]
env = _humanoid10.task_env("humanoid_2dof_noisy")
with threadpool_limits(1):
    model = LSCDE(n_centers=500, sigma=float(data["sigma"]), lam=float(data["lam"]),
                  random_state=0).fit(data["X"], data["Y"])
    planner = CEMPlanner(env.action_low, env.action_high, horizon=int(data["horizon"]),
                         population=int(data["population"]), elites=int(data["elites"]),
                         iterations=int(data["iterations"]), gamma=0.9)
    returns = ModelEnvReturns(env.model_env(model))
    times = []
    for _ in range(rounds):
        rng, warm, plans = np.random.default_rng(2), None, []
        cpu = time.process_time()
        for s in data["starts"]:
            plan = planner.plan(returns, s[None, :], rng, init=warm)
            warm = planner.shift(plan.actions)
            plans.append(plan.actions)
        times.append((time.process_time() - cpu) / len(data["starts"]))
np.savez(out, times=np.array(times), plans=np.concatenate(plans), package=statrl_drake.__file__)
"""


def run_frozen(root: str, X, Y, model, starts, settings: dict, rounds: int):
    """CPU seconds per decision (one per round) and the plans of the frozen package at
    ``root``, run in a subprocess on the same data, ``(sigma, lam)``, starts and seed."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        data, out = os.path.join(tmp, "data.npz"), os.path.join(tmp, "out.npz")
        sizes = {k: settings[k] for k in ("horizon", "population", "elites", "iterations")}
        np.savez(data, X=X, Y=Y, sigma=model.sigma_, lam=model.lam_, starts=starts, **sizes)
        env = dict(os.environ, PYTHONPATH=root, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
        done = subprocess.run(
            [sys.executable, "-c", FROZEN_WORKER, data, str(rounds), out],
            env=env, cwd=tmp, capture_output=True, text=True,
        )  # fmt: skip
        if done.returncode:
            raise SystemExit(f"the frozen package at {root} failed:\n{done.stderr[-3000:]}")
        res = np.load(out)
        return list(res["times"]), res["plans"], str(res["package"])


def load_planning(commit: str) -> types.ModuleType:
    """``statrl_drake.planning``'s ``models``, ``base``, ``cem`` and ``mppi`` at ``commit``,
    read from git and imported as the package ``_planning_<commit>`` (their imports of each
    other rewritten to it; everything else they import is today's package)."""
    name = f"_planning_{commit}"
    if name in sys.modules:
        return sys.modules[name]
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    package = types.ModuleType(name)
    package.__path__ = []
    sys.modules[name] = package
    for part in ("models", "base", "cem", "mppi"):
        where = f"{commit}:statrl_drake/planning/{part}.py"
        shown = subprocess.run(["git", "-C", root, "show", where], capture_output=True, text=True)
        if shown.returncode:
            raise SystemExit(f"cannot read {where} from git in {root}: {shown.stderr.strip()}")
        source = shown.stdout
        module = types.ModuleType(f"{name}.{part}")
        module.__file__ = f"<{commit}:statrl_drake/planning/{part}.py>"
        sys.modules[module.__name__] = module
        code = source.replace("statrl_drake.planning.", f"{name}.")
        exec(compile(code, module.__file__, "exec"), module.__dict__)
        setattr(package, part, module)
    return package


class Timers:
    """CPU seconds spent in the model's ``sample`` and the env's reward, when on."""

    def __init__(self, model, model_env) -> None:
        self.on = False
        self.draws = self.reward = 0.0
        sample, reward_fn = model.sample, model_env.reward_fn

        def timed_sample(x, rng):
            if not self.on:
                return sample(x, rng)
            t = time.process_time()
            out = sample(x, rng)
            self.draws += time.process_time() - t
            return out

        def timed_reward(s, a, nxt):
            if not self.on:
                return reward_fn(s, a, nxt)
            t = time.process_time()
            out = reward_fn(s, a, nxt)
            self.reward += time.process_time() - t
            return out

        model.sample = timed_sample
        model_env.reward_fn = timed_reward

    def reset(self, on: bool) -> None:
        self.on, self.draws, self.reward = on, 0.0, 0.0


def decisions(planner, returns, starts, seed: int = 2) -> tuple[float, np.ndarray]:
    """CPU seconds per decision and the plans of warm-started decisions from ``starts``."""
    rng, warm, out = np.random.default_rng(seed), None, []
    cpu = time.process_time()
    for s in starts:
        plan = planner.plan(returns, s[None, :], rng, init=warm)
        warm = planner.shift(plan.actions)
        out.append(plan.actions)
    return (time.process_time() - cpu) / len(starts), np.concatenate(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--budget", type=int, default=50)
    parser.add_argument("--decisions", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--population", type=int, default=500)
    parser.add_argument("--horizon", type=int, default=10)
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--sigma", type=float, help="LSCDE width; with --lam, skips the CV")
    parser.add_argument("--lam", type=float, help="LSCDE ridge parameter")
    parser.add_argument("--baseline", default=BASELINE, help="commit of the baseline planners")
    parser.add_argument("--frozen", default=FROZEN, help="frozen copy of the baseline commit "
                        "to run whole in a subprocess ('none' to skip)")  # fmt: skip
    parser.add_argument("--episode", type=int, default=20, help="decisions of the closed loop")
    args = parser.parse_args()

    from statrl_drake.experiments import _humanoid10
    from statrl_drake.experiments.planning_reach import Config, random_budget

    import statrl_drake.planning as today
    from statrl_drake.density import LSCDE
    from statrl_drake.model_based import collect_transitions
    from statrl_drake.planning import RecedingHorizonPolicy

    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}; one BLAS thread")
    old = load_planning(args.baseline)
    env = _humanoid10.task_env("humanoid_2dof_noisy")
    config = Config(budget=args.budget)
    real = random_budget(env, config, np.random.default_rng(0))
    X, Y = collect_transitions(real)
    start = time.perf_counter()
    with threadpool_limits(1):
        model = LSCDE(n_centers=500, sigma=args.sigma, lam=args.lam, random_state=0).fit(X, Y)
        if args.sigma is None or args.lam is None:  # the fixed fit the frozen copy repeats
            model = LSCDE(n_centers=500, sigma=model.sigma_, lam=model.lam_, random_state=0)
            model.fit(X, Y)
    print(
        f"LSCDE fit to {len(X)} transitions, 500 centres ({model.active_.size} active), "
        f"sigma {model.sigma_:.3g}, lam {model.lam_:.3g}: {time.perf_counter() - start:.1f} s"
    )
    model_env = env.model_env(model)
    timers = Timers(model, model_env)
    states = real.states[:, :-1].reshape(-1, env.observation_dim)
    starts = states[np.random.default_rng(1).choice(len(states), args.decisions)]
    settings = dict(
        horizon=args.horizon, population=args.population, elites=max(1, args.population // 10),
        iterations=args.iterations, gamma=0.9,
    )  # fmt: skip

    def cem(module):
        return module.CEMPlanner(env.action_low, env.action_high, **settings)

    planners = {
        "baseline": (cem(old.cem), old.models.ModelEnvReturns(model_env)),
        "numpy": (cem(today), today.ModelEnvReturns(model_env)),
        "drake": (cem(today), today.DrakePlantReturns(model_env, env.control_period)),
    }
    times: dict[str, list[float]] = {name: [] for name in planners}
    plans = {}
    with threadpool_limits(1):
        for r in range(args.rounds):
            for name in ("baseline", "numpy") if r else planners:
                cpu, plans[name] = decisions(*planners[name], starts)
                times[name].append(cpu)
            done = ", ".join(f"{k} {v[-1] * 1e3:.1f}" for k, v in times.items() if len(v) > r)
            print(f"round {r + 1}: {done} ms CPU per decision")
        if args.frozen != "none":
            print(f"frozen copy {args.frozen}: {args.rounds} rounds in a subprocess ...")
            times["frozen"], plans["frozen"], where = run_frozen(
                args.frozen, X, Y, model, starts, settings, args.rounds
            )
            print(f"  frozen ({where}): {', '.join(f'{t * 1e3:.1f}' for t in times['frozen'])}"
                  " ms CPU per decision")  # fmt: skip
            cpu, plans["numpy"] = decisions(*planners["numpy"], starts)
            times["numpy"].append(cpu)
            print(f"  numpy after it: {cpu * 1e3:.1f} ms CPU per decision")
        split = {}
        for name, (planner, returns) in planners.items():
            timers.reset(True)
            cpu, _ = decisions(planner, returns, starts)
            split[name] = (cpu, timers.draws / len(starts), timers.reward / len(starts))
            timers.reset(False)
    same = all(np.array_equal(plans["baseline"], plans[k]) for k in ("numpy", "drake"))
    print(f"\nbaseline ({args.baseline}), numpy and drake plans identical: {same}")
    if not same:
        raise SystemExit("the planners planned differently")
    print(f"per decision (population {args.population}, horizon {args.horizon}, "
          f"{args.iterations} iterations), CPU ms, median of the rounds:")  # fmt: skip
    for name, (cpu, draws, reward) in split.items():
        med = statistics.median(times[name]) * 1e3
        print(f"  {name:8s} {med:7.1f} ms  [instrumented pass {cpu * 1e3:.1f}: model draws "
              f"{draws * 1e3:.1f} ({draws / cpu:.0%}), reward {reward * 1e3:.1f} "
              f"({reward / cpu:.0%}), planner {(cpu - draws - reward) * 1e3:.1f} "
              f"({(cpu - draws - reward) / cpu:.0%})]")  # fmt: skip
    if "frozen" in times:
        same_frozen = np.array_equal(plans["frozen"], plans["numpy"])
        print(f"frozen copy's plans identical to today's: {same_frozen}"
              + ("" if same_frozen else " (its model or reward differ: the times still compare "
                 "the same problem)"))  # fmt: skip
        frozen = statistics.median(times["frozen"])
        print(f"  frozen   {frozen * 1e3:7.1f} ms  (the whole package of {args.frozen})")
    ratio = statistics.median(
        b / n for b, n in zip(times["baseline"], times["numpy"], strict=False)
    )
    bound = split["baseline"][0] / split["numpy"][1]
    print(
        f"numpy faster than the baseline: {ratio:.2f}x (target >= 4x); the model draws alone "
        f"(the same LSCDE sample calls on both) bound any planner change to {bound:.2f}x"
    )
    if "frozen" in times:
        today = statistics.median(times["numpy"])
        print(
            f"numpy faster than the frozen copy of {args.baseline}: {frozen / today:.2f}x "
            f"(target >= 4x; medians over the rounds, the frozen ones run between them)"
        )

    print(f"\nclosed loop: {args.episode} decisions of the real noisy robot per planner")
    for name in ("baseline", "numpy"):
        planner, returns = planners[name]
        policy = RecedingHorizonPolicy(planner, returns)
        with threadpool_limits(1):
            episode = env.rollout(policy, 1, args.episode, np.random.default_rng(3))
        print(
            f"  {name:8s} real return {episode.returns(0.9)[0]:7.3f}, model's estimate "
            f"{np.mean(policy.stats.expected_returns):7.3f}, "
            f"{policy.stats.cpu_seconds_per_decision * 1e3:.1f} ms CPU per decision"
        )


if __name__ == "__main__":
    main()
