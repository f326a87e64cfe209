"""Figure 3.13: average amount of exploration vs the number of kernels, GGK vs OGK (§3.3.2).

The Khepera protocol of :mod:`statrl_drake.experiments._khepera` (the robot:
:class:`statrl_drake.drake.khepera.KheperaNavigation`): per run, 200 series of 100 random
moves in the training arena, a 24 x 29 SOM graph, ``k`` kernels of width 1000 at random
nodes, LSPI, and 5 tests of 150 greedy moves from the test arena's fixed start, each
stopped at the first collision. ``summary["exploration"]`` maps each method to the mean
over runs of the per-run test average, per kernel count in ``n_kernels``; ``claims`` tests
the book's "GGK significantly above OGK" per kernel count and on the per-run mean over all
counts (one-sided paired t-tests, :mod:`statrl_drake.experiments.stats`).

Full scale (30 runs): ``statrl run fig3_13 --workers 1``, 54 min (1.1-2.6 min a run on one
core of a 2-core machine shared with other jobs, load average 6-12).

Measured (30 runs, root seed 0; kernels 10, 20, 40, 60, 80, 100): GGK 92.4, 92.3, 89.2, 86.8,
89.2, 91.0 and OGK 88.5, 88.2, 88.6, 88.6, 85.2, 87.0 (s.e. 1.1-2.3), collisions ending 8-17%
(GGK) and 13-18% (OGK) of the tests. GGK is ahead at five of the six counts by about 4 moves
(4%), significantly at 20 kernels (p = 0.008) and on the per-run mean over all counts (+2.5,
p = 0.019), not at the other counts singly. The book's gap is larger. Here both policies
drive straight through open space (all sensors 0, where both learn "forward") and, in front
of an obstacle, both mostly rock forward and backward (the book's B-C oscillation, which it
finds for OGK only; fig3_15's 2,000-move runs: rotations 2% of GGK's moves, 0.2% of OGK's),
earning +1 every other move without colliding. With our 17-degree turns, facing away from a
wall takes 5-10 reward-free moves, so at gamma 0.9 rocking is worth about as much as turning
away; the arenas and wheel speeds are ours (the book's are in missing figures).

With 41.5-degree turns (``systems/khepera_*_fastturn.yaml``: ``statrl run fig3_13 --trials 30
--set train_scenario=khepera_train_fastturn --set test_scenario=khepera_test_fastturn --set
n_kernels=20,60,100``; 30 runs, 25 min) turning pays, both explore more and the book's claim
holds: kernels 20, 60, 100: GGK 117.2, 115.0, 107.5 and OGK 111.3, 96.8, 97.4 (s.e. 1.4-3.1);
GGK ahead by +5.9 (p = 0.085), +18.2 (p < 1e-6) and +10.1 (p = 0.003), and by +11.4 on the
per-run mean over the counts (p = 0.0002).
"""

from __future__ import annotations

import pathlib

import numpy as np
from statrl_drake.experiments import _ch3, _khepera, stats

NAME = "fig3_13"
REPRODUCES = "Figure 3.13: Khepera exploration vs number of kernels, GGK vs OGK (Drake)"

Config = _khepera.KheperaConfig


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _khepera.khepera_trial(config, seed, progress)


def _per_run(trials: list[dict], key: str, methods) -> dict:
    return {m: np.array([t[key][m] for t in trials], dtype=float) for m in methods}


def _se(x: np.ndarray):
    return stats.mean_se(x)[1].tolist() if len(x) > 1 else None


def summarize(config: Config, trials: list[dict]) -> dict:
    methods = list(config.methods)
    expl = _per_run(trials, "exploration", methods)
    secs = _per_run(trials, "seconds", methods)
    out = {
        "n_kernels": list(config.n_kernels),
        "methods": methods,
        "n_runs": len(trials),
        "exploration": {m: v.mean(axis=0).tolist() for m, v in expl.items()},
        "exploration_se": {m: _se(v) for m, v in expl.items()},
        "forward_moves": {
            m: v.mean(axis=0).tolist()
            for m, v in _per_run(trials, "forward_moves", methods).items()
        },
        "collision_rate": {
            m: v.mean(axis=0).tolist()
            for m, v in _per_run(trials, "collision_rate", methods).items()
        },
        "seconds": {m: v.mean(axis=0).tolist() for m, v in secs.items()},
        "n_nodes_mean": float(np.mean([t["n_nodes"] for t in trials])),
        "n_edges_mean": float(np.mean([t["n_edges"] for t in trials])),
        "dead_units_mean": float(np.mean([t["dead_units"] for t in trials])),
        "test_steps": config.test_steps,
        "book": {"claim": "GGK significantly above OGK", **_khepera.BOOK},
    }
    if "ggk" in expl and "ogk" in expl:
        g, o = expl["ggk"], expl["ogk"]
        claims = [
            stats.paired(g[:, i], o[:, i], f"GGK explores more than OGK with {k} kernels",
                           "ggk", "ogk")
            for i, k in enumerate(config.n_kernels)
        ]  # fmt: skip
        claims.append(
            stats.paired(g.mean(axis=1), o.mean(axis=1),
                           "GGK explores more than OGK (mean over the kernel counts)", "ggk", "ogk")
        )  # fmt: skip
        out["claims"] = claims
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return _ch3.plot_kernel_curves(
        summary, "exploration", f"average amount of exploration ({summary['test_steps']} steps)",
        f"Khepera, test arena, {len(trials)} runs (mean +- s.e.)",
        pathlib.Path(out_dir) / f"{NAME}.png",
    )  # fmt: skip
