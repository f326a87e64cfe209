"""Figures 3.8 and 3.9: the arm moving from A towards the object under the GGK and the OGK
policy, as Meshcat recordings (§3.3.1).

One run as in :mod:`statrl_drake.experiments.fig3_6` (10 kernels); ``artifacts`` writes
``fig3_8_ggk.html`` and ``fig3_9_ogk.html``, replays of the greedy paths from ``A`` through
Drake's MeshcatVisualizer (``Meshcat.StaticHtml()``, no network needed); the PNG shows the
two paths as arm poses in the workspace, one every few steps.
"""

from __future__ import annotations

import pathlib

import numpy as np
from statrl_drake.experiments import _ch3, fig3_6, stats

NAME = "fig3_8_9"
REPRODUCES = "Figures 3.8/3.9: Meshcat recordings of the arm from A under GGK and OGK policies"

Config = fig3_6.Config
_FILES = {"ggk": "fig3_8_ggk.html", "ogk": "fig3_9_ogk.html"}


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return fig3_6.run_trial(config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return fig3_6.summarize(config, trials)


def _poses(arm, deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t1, t2 = np.radians(deg[:, 0]), np.radians(deg[:, 0] + deg[:, 1])
    elbow = 0.5 * np.stack([np.cos(t1), np.sin(t1)], axis=1)
    hand = elbow + 0.4 * np.stack([np.cos(t2), np.sin(t2)], axis=1)
    return elbow, hand


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    from matplotlib.patches import Circle, Rectangle

    plt = stats.pyplot()
    arm = _ch3.arm_task()
    t = trials[0]
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    for ax, method in zip(axes, ("ggk", "ogk"), strict=True):
        deg = arm.states_deg[np.asarray(t["path"][method])]
        elbow, hand = _poses(arm, deg)
        every = max(1, len(deg) // 12)
        for k in list(range(0, len(deg), every)) + [len(deg) - 1]:
            shade = 0.25 + 0.75 * k / max(1, len(deg) - 1)
            ax.plot([0, elbow[k, 0], hand[k, 0]], [0, elbow[k, 1], hand[k, 1]], "-o",
                    color=(0.2, 0.4, 0.8, shade), ms=3)  # fmt: skip
        ax.add_patch(Rectangle((-0.125, 0.56), 0.25, 0.34, color="black"))
        ax.add_patch(Circle((-0.65, 0.375), 0.035, color="tab:green"))
        ax.set_xlim(-1.0, 1.0)
        ax.set_ylim(-0.6, 1.0)
        ax.set_aspect("equal")
        reached = "reaches the object" if summary["reaches_from_A"][method] else "gets stuck"
        ax.set_title(f"{_ch3.METHOD_LABELS[method]}: {reached} ({len(deg) - 1} moves)", fontsize=9)
    return _ch3.save(fig, pathlib.Path(out_dir) / f"{NAME}.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir))


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of the trial's GGK and OGK paths from A (``statrl record``)."""
    arm = _ch3.arm_task()
    out_dir = pathlib.Path(path)
    out_dir = out_dir.parent if out_dir.suffix == ".html" else out_dir
    written = []
    for method, name in _FILES.items():
        if method in trial["path"]:
            deg = arm.states_deg[np.asarray(trial["path"][method])]
            written.append(arm.record(deg, out_dir / name, period=0.1))
    return written
