"""Benchmark of the sumi-e brush agent (§7.4): brush steps, one REINFORCE update, RL vs DP.

Prints:

- batched brush moves per second (state features, Actions 2/3, coverage label and reward)
  for N = 300 brushes on the 80 training shapes;
- rendering: footprints per second painted on an OpenCV canvas (3x supersampled);
- one REINFORCE-OB update at the book's size (300 episodes x 32 moves: the rollout, the
  gradient with the optimal baseline, the step). Target: well under a second;
- the Drake diagram's moves per second (PolicySystem + BrushSystem) beside the numpy path;
- RL drawing vs DP search per 32-move stroke on the same shapes, for several numbers of
  footprint candidates, and their ratio.

Run: ``python -m statrl_drake.experiments.bench.bench_sumie [--quick]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from statrl_drake.search.reinforce import reinforce_gradient
from statrl_drake.sumie import brush as B
from statrl_drake.sumie import dp as DP
from statrl_drake.sumie import env as E
from statrl_drake.sumie import render as R
from statrl_drake.sumie import shapes as S
from statrl_drake.sumie.system import draw_in_diagram


def _best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else 3
    lib = S.training_library()
    bank = B.ShapeBank.of(lib)
    policy = E.policy_with([0.0, -0.35, 0.55, 0.0, 0.0, 0.1, 0.2])
    rng = np.random.default_rng(0)

    n, t_max = 300, 32
    env = E.BrushEnv(bank, "upright")
    seconds = _best(lambda: env.rollout(policy, n, t_max, rng), repeats)
    print(f"brush moves/s (N={n}, T={t_max}, batched numpy): {n * t_max / seconds:,.0f}")

    strokes = E.draw(lib[:10], policy, "upright")
    n_fp = sum(len(s.radii) for s in strokes)

    def paint():
        canvas = R.Canvas(160, 160, 3, 0)
        for s in strokes:
            canvas.paint(s.centres, s.radii, s.tips, seed=1)
        canvas.image()

    seconds = _best(paint, repeats)
    print(f"rendering: {n_fp / seconds:,.0f} footprints/s ({n_fp} footprints, 10 strokes)")

    def update():
        episodes = env.rollout(policy, n, t_max, rng)
        reinforce_gradient(episodes, policy, 0.99, baseline="optimal")

    seconds = _best(update, repeats)
    print(f"one REINFORCE-OB update ({n} x {t_max} moves): {seconds:.3f} s (target < 1 s)")

    shape = lib[22]
    t0 = time.perf_counter()
    stroke = draw_in_diagram(shape, policy, "upright", np.random.default_rng(1), 32)
    drake_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    E.draw([shape], policy, "upright", rng=np.random.default_rng(1), max_steps=32, greedy=False)
    numpy_s = time.perf_counter() - t0
    moves = len(stroke.rewards)
    print(
        f"one brush, {moves} moves: Drake diagram {moves / drake_s:,.0f} moves/s, "
        f"numpy {moves / numpy_s:,.0f} moves/s"
    )

    new = S.new_shapes(2 if args.quick else 3)
    nb = B.ShapeBank.of(new)
    t0 = time.perf_counter()
    E.draw(nb, policy, "upright", max_steps=32)
    rl_s = (time.perf_counter() - t0) / len(new)
    print(f"RL drawing: {rl_s * 1e3:.1f} ms per 32-move stroke")
    for m in [5, 20, 60] if args.quick else [5, 20, 60, 100, 180]:
        t0 = time.perf_counter()
        for k in range(len(new)):
            DP.dp_stroke(nb, k, "upright", m, 32)
        dp_s = (time.perf_counter() - t0) / len(new)
        print(f"DP, {m:3d} candidates: {dp_s:8.3f} s per stroke ({dp_s / rl_s:8.1f}x RL)")


if __name__ == "__main__":
    main()
