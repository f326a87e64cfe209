"""Wall time of one SCE dimension-reduction fit (book §11.2) at the 9-joint humanoid's size.

Run ``python -m statrl_drake.experiments.bench.bench_sce``. Synthetic transitions with the
dimensions of
§11.3.2's 9-joint case and Table 11.1's sample size: n = 500 pairs, 27 inputs, 18 outputs
(``x ~ N(0, I)``, ``y = tanh(x A)`` plus §11.3.2's bimodal noise, as in ``bench_lscde``).
One ``SCEReducer.fit`` reducing 27 -> ``--dz`` dimensions (default 18, the brief's
"27 -> 18"; Table 11.2 reports ~14 chosen by CV) is timed, and split into its stages by
wrapping the functions it calls (inclusive wall times, measured in the same run):

- cross-validation of ``(sigma, lam)`` (:func:`statrl_drake.reduction.selection.lscde_cv`),
- ``S(W)`` evaluations of the line search and ``S(W)`` + gradient evaluations
  (:class:`statrl_drake.reduction.SubspaceCriterion`),
- the matrix exponentials of the geodesic and the complement ``W_perp`` (null space),
- the rest (Python overhead, orthonormalisation, bookkeeping).

With ``--cv-loss squared`` (Table 11.1's squared loss instead of the default held-out
log-loss) cross-validation at these dimensions picks the smallest width of the grid (the
18-D output wants sharp kernels and one width serves both ``z`` and ``y``); the ``z``
kernels of different centres then hardly overlap, ``S(W)`` is flat and the ascent stops
after its first line search. ``--sigma-factors`` sets the width grid.

``--restarts`` random initial projections (default 1: the time of one ascent); multiply by
the number of restarts and candidate dimensions for a full cross-validated fit.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

from statrl_drake.experiments.bench.bench_lscde import humanoid_like
from threadpoolctl import threadpool_info, threadpool_limits

import statrl_drake.reduction.grassmann as grassmann
import statrl_drake.reduction.reducers as reducers
from statrl_drake.reduction import SCEReducer
from statrl_drake.reduction.criteria import SubspaceCriterion


class StageTimer:
    """Wraps functions so each call adds its wall time and a count to a named stage."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self._undo: list = []

    def wrap(self, owner, attr: str, stage: str) -> None:
        original = getattr(owner, attr)

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds[stage] += time.perf_counter() - start
                self.calls[stage] += 1

        setattr(owner, attr, timed)
        self._undo.append((owner, attr, original))

    def restore(self) -> None:
        for owner, attr, original in reversed(self._undo):
            setattr(owner, attr, original)
        self._undo.clear()


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=500)
    p.add_argument("--dx", type=int, default=27)
    p.add_argument("--dy", type=int, default=18)
    p.add_argument("--dz", type=int, default=18)
    p.add_argument("--centers", type=int, default=100)
    p.add_argument("--restarts", type=int, default=1)
    p.add_argument("--max-iter", type=int, default=50)
    p.add_argument(
        "--sigma-factors",
        type=float,
        nargs="+",
        default=None,
        help="width grid as multiples of the median joint distance (default: the reducer's)",
    )
    p.add_argument("--cv-loss", choices=("kl", "squared"), default="kl")
    p.add_argument("--threads", type=int, default=1, help="BLAS threads (0: library default)")
    args = p.parse_args(argv)
    with threadpool_limits(args.threads or None):
        run(args)


def run(args: argparse.Namespace) -> None:
    x, y = humanoid_like(args.n, args.dx, args.dy)
    blas = [(d["internal_api"], d["num_threads"]) for d in threadpool_info()]
    print(f"n={args.n} B={args.centers} {args.dx} -> {args.dz} dims, d_y={args.dy}; BLAS {blas}")
    timer = StageTimer()
    timer.wrap(reducers, "lscde_cv", "cross-validation (sigma, lam)")
    timer.wrap(SubspaceCriterion, "value", "S(W) in the line search")
    timer.wrap(SubspaceCriterion, "value_and_grad", "S(W) and gradient")
    timer.wrap(grassmann, "expm", "expm of the geodesic")
    timer.wrap(grassmann, "complement", "W_perp (null space)")
    red = SCEReducer(
        n_components=args.dz,
        n_restarts=args.restarts,
        max_iter=args.max_iter,
        n_centers=args.centers,
        sigma_factors=args.sigma_factors,
        cv_loss=args.cv_loss,
        random_state=0,
    )
    start = time.perf_counter()
    try:
        red.fit(x, y)
    finally:
        total = time.perf_counter() - start
        timer.restore()
    print(
        f"SCEReducer.fit                       {total:8.2f} s  ({args.restarts} restart(s), "
        f"{red.n_iter_} accepted updates, sigma={red.sigma_:.3g}, lam={red.lam_:.3g}, "
        f"objective {red.objective_:.4g})"
    )
    # expm and W_perp run inside the line search's S(W) calls' caller, not inside S(W):
    # the stages below are disjoint.
    accounted = 0.0
    for stage, sec in timer.seconds.items():
        accounted += sec
        calls = timer.calls[stage]
        print(
            f"  {stage:<34} {sec:8.2f} s  {100 * sec / total:5.1f} %  "
            f"{calls:5d} calls, {1e3 * sec / max(calls, 1):7.2f} ms each"
        )
    print(
        f"  {'rest (orthonormalise, overhead)':<34} {total - accounted:8.2f} s  "
        f"{100 * (total - accounted) / total:5.1f} %"
    )


if __name__ == "__main__":
    main()
