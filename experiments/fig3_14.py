"""Figure 3.14: computation time vs the number of kernels, GGK vs OGK (§3.3.2).

The runs of :mod:`statrl_drake.experiments.fig3_13` (same protocol and seeds); the time of a
method is the wall-clock time of building its basis (for GGK: the nearest-node search and
Dijkstra from the centres on the SOM graph) plus LSPI on the 20,000 samples, per run and
kernel count, on whatever machine ran it (``summary["meta"]`` says when). The book: both
grow with the number of kernels and are comparable.

Measured (``statrl run fig3_14 --trials 5 --workers 1``, 7 min; one core of a 2-core machine
at load average ~10 from other jobs, wall seconds per method, 10 LSPI rounds on 20,000
samples): kernels 10, 20, 40, 60, 80, 100: GGK 1.5, 2.4, 4.7, 7.0, 9.5, 12.0 s; OGK 0.6, 1.4,
3.7, 5.7, 9.0, 10.3 s. Both grow monotonically and nearly linearly; GGK costs 1.05-1.3x OGK
from 40 kernels on (the nearest-node search and the Dijkstra runs are its extra; LSPI on
the design matrix dominates both), 2.6x at 10 kernels. The 30 runs of fig3_13 (load 6-12)
give 1.9-16.4 s (GGK) and 0.7-14.6 s (OGK).
"""

from __future__ import annotations

import pathlib

import numpy as np
from statrl_drake.experiments import _ch3, fig3_13, stats

NAME = "fig3_14"
REPRODUCES = "Figure 3.14: Khepera computation time vs number of kernels, GGK vs OGK"

Config = fig3_13.Config


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return fig3_13.run_trial(config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    methods = list(config.methods)
    secs = {m: np.array([t["seconds"][m] for t in trials], dtype=float) for m in methods}
    out = {
        "n_kernels": list(config.n_kernels),
        "methods": methods,
        "n_runs": len(trials),
        "seconds": {m: v.mean(axis=0).tolist() for m, v in secs.items()},
        "seconds_se": {
            m: stats.mean_se(v)[1].tolist() if len(v) > 1 else None for m, v in secs.items()
        },
        "n_iterations": {
            m: np.mean([t["n_iterations"][m] for t in trials], axis=0).tolist() for m in methods
        },
        "book": "time grows with the number of kernels; GGK and OGK comparable",
    }
    if "ggk" in secs and "ogk" in secs:
        ratio = secs["ggk"].mean(axis=0) / np.maximum(secs["ogk"].mean(axis=0), 1e-12)
        out["ggk_over_ogk"] = ratio.tolist()
        out["monotone"] = {m: bool(np.all(np.diff(v.mean(axis=0)) >= 0)) for m, v in secs.items()}
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return _ch3.plot_kernel_curves(
        summary, "seconds", "computation time [s] (basis + LSPI)",
        f"Khepera, {len(trials)} runs (mean +- s.e.)", pathlib.Path(out_dir) / f"{NAME}.png",
    )  # fmt: skip
