"""Figure 3.6: the arm's approximated value functions with 10 kernels, GGK vs OGK (§3.3.1).

One run of the protocol of :class:`statrl_drake.experiments._ch3.ArmConfig` with
``n_kernels = (10,)`` (40 basis functions with the actions): ``max_a Q-hat`` over the
joint-angle state space in log scale, the obstacle's configurations in black, the goal
states marked, and the greedy path from the start ``A``. The book: the GGK surface keeps
the obstacle's discontinuity and its path from A goes round the obstacle; the OGK one
smooths across it and its path gets stuck behind the obstacle.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
from statrl_drake.experiments import _ch3, stats

NAME = "fig3_6"
REPRODUCES = "Figure 3.6: robot-arm value functions with 10 kernels, GGK vs OGK, paths from A"


@dataclasses.dataclass
class Config(_ch3.ArmConfig):
    n_trials: int = 1
    n_kernels: tuple[int, ...] = (10,)

    def quick(self) -> Config:
        return dataclasses.replace(self, series_length=500, max_iterations=1)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    out = _ch3.arm_trial(config, seed, progress, keep_values=True)
    arm = _ch3.arm_task()
    out["path"] = {
        m: np.asarray(arm.path(np.asarray(out["greedy"][m]))).tolist() for m in config.methods
    }
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    t = trials[0]
    arm = _ch3.arm_task()
    return {
        "n_kernels": list(config.n_kernels),
        "success_rate": t["success_rate"],
        "reaches_from_A": {m: t["reaches_from_start"][m][0] for m in config.methods},
        "path_length_from_A": {m: len(t["path"][m]) - 1 for m in config.methods},
        "n_states": arm.n_states,
        "n_goals": int(arm.goal_indices.size),
        "n_nodes": t["n_nodes"],
        "book": {"n_nodes": 1605, "n_goals": 16},
    }


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    arm = _ch3.arm_task()
    t = trials[0]
    methods = list(config.methods)
    fig, axes = plt.subplots(1, len(methods), figsize=(5.5 * len(methods), 4.4))
    for ax, method in zip(np.atleast_1d(axes), methods, strict=True):
        reached = "reaches B" if summary["reaches_from_A"][method] else "does not reach B"
        im = _ch3.show_arm(
            ax, arm, np.asarray(t["values"][method]),
            f"{_ch3.METHOD_LABELS[method]} ({config.n_kernels[0]} kernels)\n"
            f"path from A {reached}; success from {t['success_rate'][method][0]:.0%} of starts",
            path=np.asarray(t["path"][method]),
        )  # fmt: skip
        fig.colorbar(im, ax=ax, label="log10 max_a Q-hat")
    np.atleast_1d(axes)[0].legend(loc="lower right", fontsize=7)
    return _ch3.save(fig, pathlib.Path(out_dir) / f"{NAME}.png")
