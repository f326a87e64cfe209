"""MPPI and CEM per decision against ``pytorch_mppi`` on the same batched 2-joint dynamics.

Run ``python -m statrl_drake.experiments.bench.bench_planning_peer [--peer-python PATH]
[--rounds R] [--decisions D] [--starts S] [--budget N] [--dynamics linear|kernel]``.

The problem, the same on both sides (arrays written to one ``.npz`` both read):

- **dynamics** ``s' = f(s, a)``, deterministic and batched, of the noisy 2-joint humanoid
  (4 states: two joint angles and their speeds; 2 actions: the target angles, in the
  task's box ``[-1, 3] x [0, 2.5]`` rad), learned from ``N`` random real trajectories
  (default 50, 5,000 transitions): ``linear`` (default) is the least-squares fit ``s' =
  [s, a, 1] W``; ``kernel`` is the conditional mean of LSCDE (500 centres, ``sigma`` 0.33,
  ``lam`` 1e-3 unless ``--sigma``/``--lam``) exported as its centres and weights, ``s' =
  y_mean + y_scale * softmax(log alpha - |x_s - u|^2 / (2 sigma^2)) V``;
- **cost** per step ``c(s', a) = (q1' - 0.7)^2 + (q2' - 1.0)^2 + 0.01 (v1'^2 + v2'^2) +
  0.001 ((a1 - 0.7)^2 + (a2 - 1.0)^2)``: hold the angles that put the hand on the task's
  target; the package maximises ``r(s, a, s') = -c(s', a)``, undiscounted;
- **planner**: horizon 10, 500 sampled sequences, temperature ``lambda = 0.1`` (cost
  units), perturbation std 0.3 of the box's half-width, one update per decision, the
  nominal sequence shifted by one step between decisions, actions clipped into the box.
  ``pytorch_mppi.MPPI`` (its default path: ``command(state)``, which shifts and
  replans) adds its perturbation cost ``lambda u^T Sigma^-1 eps`` to each sample's cost;
  the package's :class:`~statrl_drake.planning.MPPIPlanner` adds none. CEM
  (:class:`~statrl_drake.planning.CEMPlanner`) runs at the same 500 samples a decision (1
  iteration, 50 elites) and at its default 3 iterations (1,500, for the closed-loop cost);
- **closed loop**: from ``S`` start states of the real data (default 5), ``D`` decisions
  (default 30) applied to the same dynamics; the closed-loop cost is the sum of ``c`` over
  them, mean ± s.e. over the start states (the same for every round: each side's planner is
  seeded per start state).

Timing: CPU time (``time.process_time``) of the planner calls only, one thread everywhere
(``OMP/OPENBLAS/MKL_NUM_THREADS=1``, ``threadpoolctl``, ``torch.set_num_threads(1)``). ``R``
rounds (default 5) alternate the package's planners and the peer's two dtypes, the peer
run in its own environment as a subprocess of this script (``--worker`` mode, which
imports only numpy, torch and pytorch_mppi); the ratios are peer time over the package's
time per decision, median over the rounds, each round's pair measured back to back. The
split of the package's decision into model draws, reward and the planner's own sampling
and update comes from one more, instrumented pass (its timers cost a little).

Target: the package's MPPI and CEM (500 samples) >= 3x faster per decision than
``pytorch_mppi`` at either dtype, at a closed-loop cost no worse than the peer's.

Measured (linear dynamics, pytorch_mppi 0.9.1 on torch 2.13.0+cpu, load 12-16 on 2 cores,
two runs): MPPI 1.09-1.20 ms a decision, 3.3-3.6x the peer's float64 and 3.4-4.0x its
float32; CEM (500 samples) 3.2-3.5x and 3.2-3.8x (met); closed-loop cost MPPI 11.5 +- 0.9,
CEM 2.75 +- 0.34 against the peer's 15.2 +- 1.0 (float64) and 13.6 +- 1.4 (float32). With
``--dynamics kernel`` (the dynamics' own numpy float64 kernel mean dominates both sides;
one round) MPPI 50 ms against the peer's 123 ms float64 (2.5x) and 66 ms float32 (1.3x).

The peer is not a dependency: install it in a venv of its own (see the benchmarks'
README), e.g. ``python3 -m venv /work/peer-mppi-venv &&
/work/peer-mppi-venv/bin/pip install torch==2.13.0 pytorch-mppi`` (the CPU wheel of torch;
pytorch_mppi 0.9.1).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

GOAL = (0.7, 1.0)
"""Target joint angles [rad]: the hand on the 2-joint task's target."""
HORIZON, SAMPLES, TEMPERATURE, NOISE = 10, 500, 0.1, 0.3
PEER_PYTHON = "/work/peer-mppi-venv/bin/python"
ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


# --------------------------------------------------------------------------- the problem
def cost_numpy(x: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``c(s', a)`` for batches ``(n, 4)``, ``(n, 2)``."""
    g0, g1 = GOAL
    return (
        (x[:, 0] - g0) ** 2
        + (x[:, 1] - g1) ** 2
        + 0.01 * (x[:, 2] ** 2 + x[:, 3] ** 2)
        + 0.001 * ((a[:, 0] - g0) ** 2 + (a[:, 1] - g1) ** 2)
    )


def dynamics_numpy(p: dict):
    """``f(X)`` on rows ``X = [s, a]`` ``(n, 6)``, from the problem's arrays."""
    if str(p["kind"]) == "linear":
        w, b = p["W"][:-1], p["W"][-1]
        return lambda x: x @ w + b
    cx, ca, cn = p["centres_x"], p["log_alpha"], p["centres_sq"]
    v, xm, xs, ym, ys, s2 = (
        p["centres_y"],
        p["x_mean"],
        p["x_scale"],
        p["y_mean"],
        p["y_scale"],
        p["sigma2"],
    )

    def mean(x):
        z = (x - xm) / xs
        logit = ca - (np.sum(z * z, axis=1, keepdims=True) - 2.0 * z @ cx.T + cn) / (2.0 * s2)
        w = np.exp(logit - logit.max(axis=1, keepdims=True))
        return ym + ys * ((w @ v) / w.sum(axis=1, keepdims=True))

    return mean


def make_problem(args) -> dict:
    """Fit the dynamics to real random data of the noisy 2-joint task; the arrays."""
    from statrl_drake.experiments import _humanoid10
    from statrl_drake.experiments.planning_reach import Config, random_budget

    from statrl_drake.model_based import collect_transitions

    env = _humanoid10.task_env("humanoid_2dof_noisy")
    real = random_budget(env, Config(budget=args.budget), np.random.default_rng(0))
    X, Y = collect_transitions(real)
    starts = real.states[np.random.default_rng(1).choice(len(real.states), args.starts), 0]
    p = {"kind": args.dynamics, "low": env.action_low, "high": env.action_high, "starts": starts}
    if args.dynamics == "linear":
        xa = np.concatenate([X, np.ones((len(X), 1))], axis=1)
        p["W"] = np.linalg.lstsq(xa, Y, rcond=None)[0]
        fit = np.concatenate([X, np.ones((len(X), 1))], axis=1) @ p["W"]
    else:
        from threadpoolctl import threadpool_limits

        from statrl_drake.density import LSCDE

        with threadpool_limits(1):
            m = LSCDE(n_centers=500, sigma=args.sigma, lam=args.lam, random_state=0).fit(X, Y)
        keep = m.active_
        p.update(
            centres_x=m.centers_x_[keep], log_alpha=np.log(m.alpha_[keep]),
            centres_y=m.centers_y_[keep], x_mean=m.x_mean_, x_scale=m.x_scale_,
            y_mean=m.y_mean_, y_scale=m.y_scale_, sigma2=np.array(m.sigma_**2),
        )  # fmt: skip
        p["centres_sq"] = np.sum(p["centres_x"] ** 2, axis=1)
        fit = dynamics_numpy(p)(X)
    r2 = 1.0 - (Y - fit).var(axis=0) / Y.var(axis=0)
    print(f"dynamics {args.dynamics}: fitted to {len(X)} transitions, R^2 {np.round(r2, 3)}")
    return p


# ------------------------------------------------------------------------ the package
def run_ours(p: dict, decisions: int, instrument: bool = False) -> dict:
    """The package's planners in closed loop; per planner CPU ms per decision and costs."""
    from threadpoolctl import threadpool_limits

    from statrl_drake.envs.model import ModelEnv
    from statrl_drake.planning import CEMPlanner, ModelEnvReturns, MPPIPlanner

    f = dynamics_numpy(p)
    spent = {"model draws": 0.0, "reward": 0.0}

    class Dynamics:
        def sample(self, X, rng):
            if not instrument:
                return f(X)
            t = time.process_time()
            out = f(X)
            spent["model draws"] += time.process_time() - t
            return out

    def reward(s, a, nxt):
        if not instrument:
            return -cost_numpy(nxt, a)
        t = time.process_time()
        out = -cost_numpy(nxt, a)
        spent["reward"] += time.process_time() - t
        return out

    low, high = p["low"], p["high"]
    env = ModelEnv(Dynamics(), reward, lambda n, rng: np.zeros((n, 4)), low, high)
    model = ModelEnvReturns(env)
    planners = {
        "mppi": MPPIPlanner(low, high, horizon=HORIZON, population=SAMPLES, temperature=TEMPERATURE,
                            noise_std=NOISE),
        "cem": CEMPlanner(low, high, horizon=HORIZON, population=SAMPLES, elites=SAMPLES // 10,
                          iterations=1),
        "cem_3it": CEMPlanner(low, high, horizon=HORIZON, population=SAMPLES,
                              elites=SAMPLES // 10, iterations=3),
    }  # fmt: skip
    out = {}
    with threadpool_limits(1):
        for name, planner in planners.items():
            spent.update({"model draws": 0.0, "reward": 0.0})
            cpu, costs = 0.0, []
            for i, s0 in enumerate(p["starts"]):
                rng, warm, s, total = np.random.default_rng(i), None, s0[None, :], 0.0
                for _ in range(decisions):
                    t = time.process_time()
                    plan = planner.plan(model, s, rng, init=warm)
                    cpu += time.process_time() - t
                    warm = planner.shift(plan.actions)
                    a = plan.actions[:, 0]
                    s = f(np.concatenate([s, a], axis=1))
                    total += float(cost_numpy(s, a)[0])
                costs.append(total)
            n = decisions * len(p["starts"])
            out[name] = {"ms": cpu / n * 1e3, "costs": costs, "timed_ms": cpu / n * 1e3}
            if instrument:
                out[name]["split_ms"] = {k: v / n * 1e3 for k, v in spent.items()}
    return out


# --------------------------------------------------------------------------- the peer
def run_peer(path: str, dtype_name: str, decisions: int) -> dict:
    """``pytorch_mppi.MPPI`` on the problem in ``path``; runs in the peer's environment."""
    import torch
    from pytorch_mppi import MPPI

    torch.set_num_threads(1)
    dtype = {"float64": torch.float64, "float32": torch.float32}[dtype_name]
    p = dict(np.load(path))
    T = {k: torch.tensor(v, dtype=dtype) for k, v in p.items() if k != "kind"}
    g0, g1 = GOAL
    spent = {"model draws": 0.0, "reward": 0.0}
    instrument = [False]

    if str(p["kind"]) == "linear":
        w, b = T["W"][:-1], T["W"][-1]

        def f(s, u):
            return torch.cat((s, u), dim=1) @ w + b
    else:
        cx, ca, cn, v = T["centres_x"], T["log_alpha"], T["centres_sq"], T["centres_y"]
        xm, xs, ym, ys, s2 = T["x_mean"], T["x_scale"], T["y_mean"], T["y_scale"], T["sigma2"]

        def f(s, u):
            z = (torch.cat((s, u), dim=1) - xm) / xs
            logit = ca - (torch.sum(z * z, dim=1, keepdim=True) - 2.0 * z @ cx.T + cn) / (2 * s2)
            w = torch.exp(logit - logit.max(dim=1, keepdim=True).values)
            return ym + ys * ((w @ v) / w.sum(dim=1, keepdim=True))

    def cost(x, a):
        return (
            (x[:, 0] - g0) ** 2
            + (x[:, 1] - g1) ** 2
            + 0.01 * (x[:, 2] ** 2 + x[:, 3] ** 2)
            + 0.001 * ((a[:, 0] - g0) ** 2 + (a[:, 1] - g1) ** 2)
        )

    def timed(fn, key):
        def call(s, u):
            if not instrument[0]:
                return fn(s, u)
            t = time.process_time()
            out = fn(s, u)
            spent[key] += time.process_time() - t
            return out

        return call

    low, high = T["low"], T["high"]
    sd = NOISE * 0.5 * (high - low)
    mid = 0.5 * (low + high)

    def closed_loop():
        cpu, costs = 0.0, []
        for i, s0 in enumerate(T["starts"]):
            torch.manual_seed(i)
            mppi = MPPI(
                timed(f, "model draws"), timed(cost, "reward"), 4, torch.diag(sd**2),
                num_samples=SAMPLES, horizon=HORIZON, lambda_=TEMPERATURE, u_min=low,
                u_max=high, u_init=mid, U_init=mid.repeat(HORIZON, 1),
            )  # fmt: skip
            s, total = s0[None, :], 0.0
            for _ in range(decisions):
                t = time.process_time()
                a = mppi.command(s[0])
                cpu += time.process_time() - t
                s = f(s, a[None, :])
                total += float(cost(s, a[None, :])[0])
            costs.append(total)
        return cpu / (decisions * len(T["starts"])) * 1e3, costs

    ms, costs = closed_loop()
    instrument[0] = True
    timed_ms, _ = closed_loop()
    n = decisions * len(T["starts"])
    split = {k: v / n * 1e3 for k, v in spent.items()}
    return {"ms": ms, "costs": costs, "split_ms": split, "timed_ms": timed_ms}


def peer_versions(python: str) -> str:
    code = "import importlib.metadata as m; print(m.version('pytorch-mppi'), m.version('torch'))"
    done = subprocess.run([python, "-c", code], check=True, capture_output=True, text=True)
    mppi, torch = done.stdout.split()
    return f"pytorch_mppi {mppi}, torch {torch}"


def call_peer(python: str, path: str, dtype: str, decisions: int) -> dict:
    cmd = [python, str(pathlib.Path(__file__).resolve()), "--worker", path, dtype, str(decisions)]
    env = {**os.environ, **ONE_THREAD}
    done = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return json.loads(done.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------------------------ report
def mean_se(costs) -> str:
    from statrl_drake.experiments import stats  # here: the peer's venv runs only the worker

    mean, se = stats.mean_se(costs)
    return f"{mean:7.3f} ± {se if len(costs) > 1 else float('nan'):.3f}"


def split_text(run: dict) -> str:
    """The instrumented pass: its time, model draws, reward and the planner's rest."""
    total, split = run["timed_ms"], run["split_ms"]
    rest = total - sum(split.values())
    parts = [f"{k} {v:.3f}" for k, v in split.items()] + [f"planner {rest:.3f}"]
    return f"instrumented {total:.3f}: " + ", ".join(parts) + " ms"


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        path, dtype, decisions = sys.argv[2], sys.argv[3], int(sys.argv[4])
        print(json.dumps(run_peer(path, dtype, decisions)))
        return
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--peer-python", default=PEER_PYTHON)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--decisions", type=int, default=30)
    parser.add_argument("--starts", type=int, default=5)
    parser.add_argument("--budget", type=int, default=50)
    parser.add_argument("--dynamics", choices=("linear", "kernel"), default="linear")
    parser.add_argument("--sigma", type=float, default=0.33, help="LSCDE width (kernel)")
    parser.add_argument("--lam", type=float, default=1e-3, help="LSCDE ridge (kernel)")
    args = parser.parse_args()
    os.environ.update(ONE_THREAD)
    if not pathlib.Path(args.peer_python).exists():
        raise SystemExit(
            f"no peer python at {args.peer_python}: install pytorch_mppi in a venv of its own "
            "(experiments/bench/README.md) or pass --peer-python"
        )
    print(f"machine: {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    print(f"peer: {peer_versions(args.peer_python)} ({args.peer_python})")
    p = make_problem(args)
    dtypes = ("float64", "float32")
    ours: dict[str, list] = {}
    peer: dict[str, list] = {d: [] for d in dtypes}
    with tempfile.TemporaryDirectory() as tmp:
        path = str(pathlib.Path(tmp) / "problem.npz")
        np.savez(path, **p)
        for r in range(args.rounds):
            got = run_ours(p, args.decisions)
            for name, res in got.items():
                ours.setdefault(name, []).append(res)
            for d in dtypes:
                peer[d].append(call_peer(args.peer_python, path, d, args.decisions))
            line = ", ".join(f"{k} {v['ms']:.3f}" for k, v in got.items())
            line += ", " + ", ".join(f"peer {d} {peer[d][-1]['ms']:.3f}" for d in dtypes)
            print(f"round {r + 1}: ms/decision CPU: {line}")
        split = run_ours(p, args.decisions, instrument=True)

    def med(runs):
        return statistics.median(x["ms"] for x in runs)

    print(f"\nper decision, CPU ms (median of {args.rounds} rounds), closed-loop cost over "
          f"{args.decisions} decisions (mean ± s.e. over {args.starts} starts):")  # fmt: skip
    for d in dtypes:
        print(f"  peer MPPI {d}: {med(peer[d]):7.3f} ms  cost {mean_se(peer[d][0]['costs'])}  "
              f"[{split_text(peer[d][-1])}]")  # fmt: skip
    for name, runs in ours.items():
        ratios = {
            d: statistics.median(x["ms"] / y["ms"] for x, y in zip(peer[d], runs, strict=True))
            for d in dtypes
        }
        print(f"  {name:12s}:  {med(runs):7.3f} ms  cost {mean_se(runs[0]['costs'])}  "
              f"[{split_text(split[name])}]")  # fmt: skip
        print(f"      {name} faster than the peer: {ratios['float64']:.2f}x its float64, "
              f"{ratios['float32']:.2f}x its float32 (target >= 3x)")  # fmt: skip


if __name__ == "__main__":
    main()
