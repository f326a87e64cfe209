"""CPU time of one fig10_12 trial (M-PGPE(LSCDE) on the noisy 9-joint humanoid), an older
commit against today's, on the same first updates, in one run.

Run ``python -m statrl_drake.experiments.bench.bench_fig10_12_trial [--old DIR] [--new DIR]
[--updates U] [--seed S] [--budget N] [--sigma S --lam L] [--truncated] [--serial]
[--deadline SECONDS] [--keep DIR]``.

``--sigma`` and ``--lam`` fix LSCDE's ``(sigma, lam)`` (both commits then fit without the
cross-validation, whose cost is ``bench_lscde``'s; the setup printed is then without it).

``DIR`` is a checkout of the package (a frozen copy, ``git worktree add --detach DIR COMMIT``);
the default old one is ``/work/frozen-ba5f65f`` and the default new one this checkout. Each
runs ``fig10_12.run_trial`` of its own code in a subprocess (``PYTHONPATH=DIR``, one BLAS
thread), with the figure's settings (1,000 real trajectories, LSCDE with 5,000 centres fitted
to 10,000 of their transitions, 1,000 + 1,000 artificial trajectories of 100 steps an update)
but ``U`` updates (default 50) of M-PGPE(LSCDE) only, and the same seed. ``--truncated`` adds
today's code with the LSCDE model's ``sampler="truncated"`` (its default ``sampler_tol``).
The variants run at the same time (two cores) unless ``--serial``; their CPU times are their
own processes' (``resource.getrusage``), which a loaded machine inflates much less than wall
time. Each writes its CPU time at every update to a file as it goes (in ``--keep DIR``, or a
temporary directory), so a run stopped at ``--deadline`` (wall seconds; the workers are then
ended) still reports the setup and the updates reached, each variant on its own count.

Each subprocess reports the CPU time at every update (the search's callback): the setup
(collecting the real budget, fitting LSCDE including its cross-validation, the first test)
is the time to the first update; an update's cost is the median increment between updates
(the increments at test updates, every ``test_every`` = 50, include a test of real
episodes, reported apart). The full trial of 1,000 updates is then estimated as setup +
999 updates + 20 tests, and the ratio new / old printed beside the target (a quarter).
The IW-PGPE line of the figure is not timed (its code did not change).

Measured (``--budget 100 --sigma 1.05 --lam 0.001 --updates 6``, ba5f65f against fb5f568,
side by side, load ~15-20 on 2 cores, one BLAS thread): an update 10.9 s CPU old, 11.4 s new
(1.04x: the same code path, the exact sampler, and the same test returns); a test ~6 s; the
fit at fixed ``(sigma, lam)`` 27 s; a full trial estimated 3.1 h CPU old, 3.2 h new, without
the cross-validation (target a quarter: not met). The updates are 97 % of a trial and the
model draws ~90 % of an update (``bench_mpgpe``), so the trial's cost is the sampler's.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

OLD = "/work/frozen-ba5f65f"
TARGET = 0.25
"""Today's trial at most this fraction of the old one's CPU time."""

WORKER = r"""
import dataclasses, json, resource, sys, time
import statrl_drake
from statrl_drake.experiments import _humanoid10, fig10_12

updates, seed, truncated, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "1", sys.argv[4]
budget = int(sys.argv[5])
fixed = None if sys.argv[6] == "none" else (float(sys.argv[6]), float(sys.argv[7]))
marks_file = open(out + ".marks", "w", buffering=1)
print(json.dumps({"package": statrl_drake.__file__}), file=marks_file)

def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime

start = cpu()
if truncated:
    make_model = _humanoid10.make_model
    def truncated_model(*args, **kwargs):
        model = make_model(*args, **kwargs)
        model.sampler = "truncated"
        return model
    _humanoid10.make_model = truncated_model
config = dataclasses.replace(fig10_12.Config(), n_iterations=updates, methods=("m_pgpe_lscde",),
                             budget=budget)
from statrl_drake.density import LSCDE
fit = LSCDE.fit
def timed_fit(self, *args, **kwargs):
    print(json.dumps({"fit_start": cpu() - start}), file=marks_file)
    try:
        return fit(self, *args, **kwargs)
    finally:
        print(json.dumps({"fit_end": cpu() - start}), file=marks_file)
LSCDE.fit = timed_fit
if fixed is not None:  # the (sigma, lam) given: the fit without its cross-validation
    init = LSCDE.__init__
    def fixed_init(self, *args, **kwargs):
        init(self, *args, **kwargs)
        self.sigma = fixed[0] if self.sigma is None else self.sigma
        self.lam = fixed[1] if self.lam is None else self.lam
    LSCDE.__init__ = fixed_init
marks = []
def progress(done, total=None):
    marks.append(cpu() - start)
    print(json.dumps({"update": len(marks), "cpu": marks[-1]}), file=marks_file)
trial = fig10_12.run_trial(config, seed, progress)
m = trial["m_pgpe_lscde"]
marks_file.close()
phases = {}
for line in open(out + ".marks"):
    phases.update({k: v for k, v in json.loads(line).items() if k in ("fit_start", "fit_end")})
json.dump({"package": statrl_drake.__file__, "marks": marks, "total": cpu() - start, **phases,
           "test_every": config.test_every, "test_return": m["test_return"],
           "iterations": m["iterations"], "sigma": m.get("sigma"), "lam": m.get("lam"),
           "active_centres": m.get("active_centres")}, open(out, "w"))
"""


def launch(name: str, root: str, updates: int, seed: int, truncated: bool, tmp: str, budget: int,
           fixed: tuple[str, str]):  # fmt: skip
    out = os.path.join(tmp, f"{name}.json")
    env = dict(os.environ, PYTHONPATH=root, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1")  # fmt: skip
    flag = "1" if truncated else "0"
    args = [sys.executable, "-c", WORKER, str(updates), str(seed), flag, out, str(budget), *fixed]
    log = open(os.path.join(tmp, f"{name}.log"), "w")
    proc = subprocess.Popen(args, env=env, cwd=tmp, stdout=log, stderr=subprocess.STDOUT)
    return proc, out, log


def partial(out: str) -> dict | None:
    """What an unfinished worker has written: its package and CPU time per update."""
    path = pathlib.Path(out + ".marks")
    if not path.exists():
        return None
    lines = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    if not lines:
        return None
    marks = [line["cpu"] for line in lines[1:] if "cpu" in line]
    phases = {k: line[k] for line in lines for k in ("fit_start", "fit_end") if k in line}
    return {"package": lines[0]["package"], "marks": marks, "test_every": 50, **phases,
            "total": marks[-1] if marks else float("nan"), "test_return": [], "sigma": None,
            "lam": None, "active_centres": None, "partial": True}  # fmt: skip


def summary(res: dict, n_full: int = 1000, scale: float = 1.0) -> dict:
    marks = np.asarray(res["marks"])
    every = res["test_every"]
    if marks.size < 2:
        nan = float("nan")
        return {"setup": nan, "fit": nan, "collect": nan, "update": nan, "test": 0.0, "full": nan}
    steps = np.diff(marks)  # increment k is update k + 2 (1-based)
    numbers = np.arange(2, marks.size + 1)
    # m_pgpe tests every test_every updates and after the last one
    tested = (numbers % every == 0) | ((numbers == marks.size) & (not res.get("partial")))
    update = float(np.median(steps[~tested])) if np.any(~tested) else float("nan")
    test = float(np.mean(steps[tested]) - update) if np.any(tested) else 0.0
    setup = float(marks[0] - update)  # the time to the first update, less that update
    fit = res.get("fit_end", np.nan) - res.get("fit_start", np.nan)
    collect = res.get("fit_start", np.nan)  # imports, the env, the budget's rollouts
    # the budget's rollouts scale with the budget; the rest of the setup does not
    extra = (scale - 1.0) * collect if np.isfinite(collect) else 0.0
    full = setup + extra + n_full * update + (n_full // every) * test
    return {"setup": setup, "fit": fit, "collect": collect, "update": update, "test": test,
            "full": full}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    root = str(pathlib.Path(__file__).resolve().parents[2])
    parser.add_argument("--old", default=OLD)
    parser.add_argument("--new", default=root)
    parser.add_argument("--updates", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--truncated", action="store_true")
    parser.add_argument("--serial", action="store_true")
    parser.add_argument("--budget", type=int, default=1000, help="real trajectories (the "
                        "figure's 1,000; fewer collect faster, the model and updates unchanged "
                        "while budget x 100 >= fit_samples)")  # fmt: skip
    parser.add_argument("--sigma", type=float, help="LSCDE width; with --lam, no CV")
    parser.add_argument("--lam", type=float, help="LSCDE ridge parameter")
    parser.add_argument("--deadline", type=float, help="wall seconds before the workers end")
    parser.add_argument("--keep", help="directory for the workers' files (default: temporary)")
    args = parser.parse_args(argv)
    if (args.sigma is None) != (args.lam is None):
        parser.error("--sigma and --lam go together")
    fixed = ("none", "none") if args.sigma is None else (str(args.sigma), str(args.lam))
    variants = {"old": (args.old, False), "new": (args.new, False)}
    if args.truncated:
        variants["new, truncated sampler"] = (args.new, True)
    print(
        f"fig10_12 trial, M-PGPE(LSCDE), first {args.updates} updates, seed {args.seed}; one "
        f"BLAS thread per process; load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    results = {}
    began = time.perf_counter()
    with tempfile.TemporaryDirectory() as scratch:
        tmp = args.keep or scratch
        os.makedirs(tmp, exist_ok=True)
        running = {}
        for name, (where, truncated) in variants.items():
            running[name] = launch(
                name, where, args.updates, args.seed, truncated, tmp, args.budget, fixed
            )
            if args.serial:
                running[name][0].wait()
        for name, (proc, out, log) in running.items():
            left = None if args.deadline is None else args.deadline - (time.perf_counter() - began)
            try:
                proc.wait(timeout=None if left is None else max(left, 1.0))
            except subprocess.TimeoutExpired:
                proc.terminate()
                proc.wait()
            log.close()
            if proc.returncode == 0:
                results[name] = json.loads(pathlib.Path(out).read_text())
                continue
            got = partial(out)
            if got is None or not got["marks"]:
                text = pathlib.Path(tmp, f"{name}.log").read_text()[-3000:]
                print(f"{name}: no update reached (exit {proc.returncode}):\n{text}")
                continue
            results[name] = got
        print(f"(wall {time.perf_counter() - began:.0f} s)")
    scale = 1000 / args.budget
    rows = {name: summary(res, scale=scale) for name, res in results.items()}
    cv = " and CV" if args.sigma is None else " at the given (sigma, lam), no CV"
    for name, res in results.items():
        s = rows[name]
        reached = len(res["marks"])
        state = " (stopped at the deadline)" if res.get("partial") else ""
        print(
            f"  {name:24s} [{res['package']}]\n"
            f"    setup {s['setup']:7.1f} s CPU (to the fit: {s['collect']:.1f} s for imports, the "
            f"env and {args.budget} real trajectories; LSCDE fit{cv} {s['fit']:.1f} s); "
            f"update {s['update']:6.2f} s; test {s['test']:6.2f} s; "
            f"{reached} updates in {res['total']:.0f} s{state}"
        )
        if not res.get("partial"):
            print(
                f"    LSCDE sigma {res['sigma']:.3g}, lam {res['lam']:.3g}, "
                f"{res['active_centres']} active centres; test returns "
                f"{', '.join(f'{r:.3f}' for r in res['test_return'])}"
            )
        print(
            f"    full trial (1,000 real trajectories, 1,000 updates, 20 tests) estimated "
            f"{s['full'] / 3600:6.2f} h CPU"
        )
    if "old" not in rows:
        return
    old = rows["old"]
    for name in rows:
        if name == "old":
            continue
        new = rows[name]
        ratio = new["full"] / old["full"]
        verdict = "met" if ratio <= TARGET else "NOT met"
        print(
            f"{name}: full trial {ratio:.2f} of the old one's CPU time (target <= {TARGET:g}: "
            f"{verdict}); an update {new['update'] / old['update']:.2f}, the setup "
            f"{new['setup'] / old['setup']:.2f} of the old"
        )


if __name__ == "__main__":
    main()
