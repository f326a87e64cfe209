"""Benchmarks of robust policy evaluation (ch. 6) and the camera path:
``python -m statrl_drake.experiments.bench.bench_lapi [--scales 1,10]
[--solvers frisch_newton,clarabel] [--forms primal] [--frames 300]``.

Prints

1. one policy evaluation at the acrobot's size (``scale = 1``: 20 x 150 samples, 405
   kernels; ``scale = 10``: 10 times the episodes, 30,000 x 405) under the squared loss
   (LSPI's closed form) and the absolute loss (LAPI's LP) with each solver: the default
   Frisch-Newton interior point (:mod:`statrl_drake.value.frisch_newton`; setup = the thin
   SVD of the design), Clarabel on the book's primal program (and with ``--forms both``
   also its dual), and optionally ``highs`` (scipy's HiGHS interior point on the same LP):
   wall time, iterations, setup and solve time, the objective reached, and the primal LP's
   size (constraints, non-zeros);
2. frames per second of the camera path: rendering alone (Drake RgbdSensor, VTK), and
   rendering plus noise plus OpenCV detection.

The design comes from random-policy episodes of the Drake acrobot; the times depend on the
machine and its load (they are printed with ``os.getloadavg()``); run with
``OMP_NUM_THREADS=1`` for the one-core numbers of a trial.

Measured on this 2-core machine, one BLAS thread, in one run at load average 3.1 from other
jobs (wall times):

============  =======  =============================  ================================
T x B         squared  absolute, Frisch-Newton        absolute, Clarabel (primal)
============  =======  =============================  ================================
3000 x 405    0.04 s   0.58 s, 21 it., 0.0424827337   20.1 s, 22 it., 0.0424827381
30,000 x 405  0.14 s   6.69 s, 29 it., 0.0316519682   172.9 s, 20 it., 0.0316519759
============  =======  =============================  ================================

(the Frisch-Newton setup, the thin SVD, is 0.18 s and 1.84 s of it). So 35x and 26x faster
than Clarabel, with a slightly lower objective; at load average 9.4 the same cases took
3.3 s / 123 s and 68 s / (Clarabel not finished). HiGHS's interior point (``highs``) took
98 s at 3000 x 405 at load 6 and stopped at 0.0424827569, 5e-7 above the optimum.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np


def _design(scale: int, rng: np.random.Generator):
    from statrl_drake.experiments.classic_lspi import features_for, make_env

    from statrl_drake.policies import GibbsPolicy
    from statrl_drake.value import bellman_design

    features = features_for("acrobot")
    policy = GibbsPolicy(features, np.zeros(features.n_features), tau=1.0)
    episodes = make_env("acrobot").rollout(policy, 20 * scale, 150, rng)
    return bellman_design(episodes, features, policy, 1.0)


def _highs(psi: np.ndarray, r: np.ndarray):
    """The absolute-loss LP ``min mean(u + v)`` s.t. ``Psi theta - u + v = r`` in HiGHS's
    interior point (scipy), as a third, independent solver; returns (theta, iterations)."""
    from scipy import optimize, sparse

    n, b = psi.shape
    c = np.concatenate([np.zeros(b), np.full(2 * n, 1.0 / n)])
    eye = sparse.identity(n, format="csc")
    a_eq = sparse.hstack([sparse.csc_matrix(psi), -eye, eye], format="csc")
    bounds = [(None, None)] * b + [(0, None)] * (2 * n)
    res = optimize.linprog(c, A_eq=a_eq, b_eq=r, bounds=bounds, method="highs-ipm")
    if res.status != 0:
        raise RuntimeError(f"HiGHS: {res.message}")
    return res.x[:b], int(getattr(res, "nit", -1))


def bench_evaluation(scales: list[int], solvers: list[str], forms: list[str]) -> None:
    from statrl_drake.value import IllConditionedWarning, solve_q
    from statrl_drake.value.robust import _program, loss_value, solve_loss

    print("1. one policy evaluation, acrobot design (405 kernels)")
    print(f"   load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores, "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")  # fmt: skip
    for scale in scales:
        design = _design(scale, np.random.default_rng(scale))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            t0 = time.perf_counter()
            solve_q(design)
            t_sq = time.perf_counter() - t0
        print(f"   T = {design.n:6d} x B = {design.psi.shape[1]}: squared loss (closed form) "
              f"{t_sq:7.3f} s", flush=True)  # fmt: skip
        runs = [(s, "primal") for s in solvers if s != "clarabel"]
        runs += [("clarabel", f) for f in forms] if "clarabel" in solvers else []
        for solver, form in runs:
            t0 = time.perf_counter()
            if solver == "highs":
                theta, iterations = _highs(design.psi, design.rewards)
                setup = solve = float("nan")
                objective = loss_value(design.psi @ theta - design.rewards, "absolute")
            else:
                fit = solve_loss(design.psi, design.rewards, "absolute", solver=solver,
                                 form=form)  # fmt: skip
                iterations, setup, solve = fit.iterations, fit.setup_time, fit.solve_time
                objective = fit.objective
            wall = time.perf_counter() - t0
            label = solver if solver != "clarabel" else f"clarabel {form}"
            print(f"   absolute, {label:16s} {wall:8.2f} s ({wall / t_sq:6.0f} x squared; "
                  f"{iterations} iterations, setup {setup:.2f} s, solve {solve:.2f} s, "
                  f"objective {objective:.10f})", flush=True)  # fmt: skip
        _, _, a, _, _, _ = _program(design.psi, design.rewards, np.ones(design.n), "absolute", {})
        print(f"   the book's primal LP: {a.shape[0]} constraints x {a.shape[1]} variables, "
              f"{a.nnz} non-zeros (sparse)", flush=True)  # fmt: skip


def bench_camera(n_frames: int) -> None:
    from statrl_drake.drake.camera import AcrobotCamera, CameraUnavailableError

    print("2. camera path (160 x 120 RGB)")
    try:
        camera = AcrobotCamera()
    except CameraUnavailableError as err:
        print(f"   unavailable: {err}")
        return
    rng = np.random.default_rng(0)
    states = np.column_stack([rng.uniform(-np.pi, np.pi, (n_frames, 2)), np.zeros((n_frames, 2))])
    t0 = time.perf_counter()
    for x in states:
        camera.render(x)
    t_render = time.perf_counter() - t0
    t0 = time.perf_counter()
    detection = camera.measure(states, rng)
    t_all = time.perf_counter() - t0
    err = np.abs(detection.height - camera.true_height(states))
    print(f"   render only: {n_frames / t_render:6.1f} frames/s; render + noise + detection: "
          f"{n_frames / t_all:6.1f} frames/s")  # fmt: skip
    print(f"   |height error| median {np.median(err):.4f} m, 99th percentile "
          f"{np.quantile(err, 0.99):.3f} m, beyond 0.1 m {np.mean(err > 0.1):.1%}")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scales", default="1,10", help="sample multiples, e.g. 1,10")
    parser.add_argument("--frames", type=int, default=300, help="camera frames to time")
    parser.add_argument("--solvers", default="frisch_newton,clarabel",
                        help="frisch_newton, clarabel, highs (comma-separated)")  # fmt: skip
    parser.add_argument("--forms", default="primal", help="Clarabel's forms: primal, dual or both")
    args = parser.parse_args(argv)
    scales = [int(s) for s in args.scales.split(",") if s]
    if scales:
        forms = ["primal", "dual"] if args.forms == "both" else args.forms.split(",")
        bench_evaluation(scales, [s for s in args.solvers.split(",") if s], forms)
    if args.frames > 0:
        bench_camera(args.frames)


if __name__ == "__main__":
    main()
