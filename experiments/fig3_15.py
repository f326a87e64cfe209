"""Figure 3.15 (and 3.16 / 3.17): map building, and Meshcat recordings of the two policies.

One run of the Khepera protocol (:mod:`statrl_drake.experiments._khepera`) with 80 kernels of
width 1000: from the test arena's start, each greedy policy moves 2,000 times (a collision
does not stop it here: the robot stays where it was and goes on) and its path is drawn on
the arena's floor plan. ``summary["coverage"]`` is the fraction of the arena's free 5 cm
cells the robot's centre visits; the book: GGK covers a broad part of the arena, OGK only
the area around the start. ``artifacts`` writes ``fig3_16_ggk.html`` and
``fig3_17_ogk.html``, Meshcat replays (``Meshcat.StaticHtml()``) of each policy's first
``record_steps`` moves.

Measured (one run, root seed 0, ``statrl run fig3_15``, 48 s): coverage GGK 17%, OGK 7% of
the 296 free cells; 0 and 1 collisions. Both go straight up the start room, then spend most
moves rocking forward and backward at walls while the heading noise slowly turns them; GGK
went along the top wall to the partition and back and down to the start room's bottom-left
corner; OGK along the top wall to the partition only.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
from statrl_drake.experiments import _khepera, stats

NAME = "fig3_15"
REPRODUCES = "Figures 3.15-3.17: Khepera map building and Meshcat recordings, GGK vs OGK"

_FILES = {"ggk": "fig3_16_ggk.html", "ogk": "fig3_17_ogk.html"}


@dataclasses.dataclass
class Config(_khepera.KheperaConfig):
    n_trials: int = 1
    n_kernels: tuple[int, ...] = (80,)
    map_steps: int = 2000
    cell: float = 0.05
    """Side of the coverage cells (m)."""
    record_steps: int = 300

    def quick(self) -> Config:
        return dataclasses.replace(super().quick(), n_kernels=(10,), map_steps=40, record_steps=20)


def coverage(task, poses: np.ndarray, cell: float) -> tuple[float, int]:
    """Fraction of the free cells (centre collision-free for the robot) the poses visit."""
    lx, ly = task.arena.size
    nx, ny = int(np.ceil(lx / cell)), int(np.ceil(ly / cell))
    cx = -lx / 2 + cell * (np.arange(nx) + 0.5)
    cy = -ly / 2 + cell * (np.arange(ny) + 0.5)
    free = np.array([[not task.collides(np.array([x, y, 0.0])) for y in cy] for x in cx])
    ix = np.clip(((poses[:, 0] + lx / 2) / cell).astype(int), 0, nx - 1)
    iy = np.clip(((poses[:, 1] + ly / 2) / cell).astype(int), 0, ny - 1)
    seen = np.zeros_like(free)
    seen[ix, iy] = True
    return float((seen & free).sum() / max(1, free.sum())), int(free.sum())


def run_trial(config: Config, seed: int, progress=None) -> dict:
    run = _khepera.learn_policies(config, seed, int(config.n_kernels[0]))
    test = _khepera.task(config.test_scenario)
    out = {**run["info"], "poses": {}, "collisions": {}, "rewards": {}, "coverage": {}}
    for i, (m, policy) in enumerate(run["policies"].items()):
        rng = run["rng"].spawn(len(run["policies"]))[i]
        r = test.run(policy, config.map_steps, rng, start=test.start_pose)
        out["poses"][m] = r["poses"].tolist()
        out["collisions"][m] = int(r["collided"].sum())
        out["rewards"][m] = float(r["rewards"].sum())
        out["coverage"][m], out["free_cells"] = coverage(test, r["poses"], config.cell)
        if progress is not None:
            progress(i + 1, len(run["policies"]))
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    t = trials[0]
    return {
        "n_kernels": int(config.n_kernels[0]),
        "map_steps": config.map_steps,
        "coverage": t["coverage"],
        "free_cells": t["free_cells"],
        "collisions": t["collisions"],
        "sum_of_rewards": t["rewards"],
        "book": "GGK maps a broad part of the arena, OGK only the area near the start",
    }


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    test = _khepera.task(config.test_scenario)
    t = trials[0]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    for ax, method in zip(axes, ("ggk", "ogk"), strict=True):
        _khepera.draw_arena(ax, test.scenario)
        if method not in t["poses"]:
            continue
        p = np.asarray(t["poses"][method])
        ax.plot(p[:, 0], p[:, 1], "-", lw=0.6, color="tab:blue")
        ax.plot(p[0, 0], p[0, 1], "s", ms=8, mfc="none", mec="red")
        ax.set_title(f"{_khepera.METHOD_LABELS[method]}: {config.map_steps} moves, coverage "
                     f"{summary['coverage'][method]:.0%}, {summary['collisions'][method]} "
                     "collisions", fontsize=9)  # fmt: skip
    return _khepera.save(fig, pathlib.Path(out_dir) / f"{NAME}.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir))


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of the trial's GGK and OGK paths in the test arena (``statrl record``)."""
    test = _khepera.task(config.test_scenario)
    out_dir = pathlib.Path(path)
    out_dir = out_dir.parent if out_dir.suffix == ".html" else out_dir
    written = []
    for method, name in _FILES.items():
        if method in trial["poses"]:
            poses = np.asarray(trial["poses"][method])[: config.record_steps + 1]
            written.append(test.record(poses, out_dir / name))
    return written
