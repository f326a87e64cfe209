"""Benchmarks of robust policy evaluation (ch. 6) and the camera path:
``python -m statrl_drake.experiments.bench.bench_lapi [--scales 1,10] [--forms primal]
[--frames 300]``.

Prints

1. one policy evaluation at the acrobot's size (``scale = 1``: 20 x 150 samples, 405
   kernels; ``scale = 10``: 10 times the episodes) under the squared loss (LSPI's closed
   form) and the absolute loss (LAPI's LP, Clarabel; the book's primal form, and with
   ``--forms both`` also its dual): wall time, Clarabel's iterations, setup and solve
   time, and the primal LP's size (constraints, non-zeros);
2. frames per second of the camera path: rendering alone (Drake RgbdSensor, VTK), and
   rendering plus noise plus OpenCV detection.

The design comes from random-policy episodes of the Drake acrobot; the times depend on the
machine and its load (they are printed with ``os.getloadavg()``).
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


def bench_evaluation(scales: list[int], forms: list[str]) -> None:
    from statrl_drake.value import IllConditionedWarning, solve_q
    from statrl_drake.value.robust import _program, solve_loss

    print("1. one policy evaluation, acrobot design (405 kernels)")
    print(f"   load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for scale in scales:
        design = _design(scale, np.random.default_rng(scale))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            t0 = time.perf_counter()
            solve_q(design)
            t_sq = time.perf_counter() - t0
        _, _, a, _, _, _ = _program(design.psi, design.rewards, np.ones(design.n), "absolute", {})
        for form in forms:
            t0 = time.perf_counter()
            fit = solve_loss(design.psi, design.rewards, "absolute", form=form)
            t_abs = time.perf_counter() - t0
            print(f"   T = {design.n:6d}: squared {t_sq:7.3f} s | absolute ({form}) {t_abs:7.2f} s "
                  f"(Clarabel {fit.iterations} iterations, setup {fit.setup_time:.2f} s, solve "
                  f"{fit.solve_time:.2f} s)", flush=True)  # fmt: skip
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
    parser.add_argument("--forms", default="primal", help="LP forms: primal, dual or both")
    args = parser.parse_args(argv)
    scales = [int(s) for s in args.scales.split(",") if s]
    if scales:
        forms = ["primal", "dual"] if args.forms == "both" else args.forms.split(",")
        bench_evaluation(scales, forms)
    if args.frames > 0:
        bench_camera(args.frames)


if __name__ == "__main__":
    main()
