"""Figure 3.3: value functions of GGK, OGK, GLE and DW on the two-room grid world (§3.2).

Protocol: :mod:`statrl_drake.experiments._ch3` (20 random walks of 500 steps per data set,
40 basis functions of each family times 4 actions, Bellman-residual LSPI). The figure shows
the first data set's ``V-hat = max_a Q-hat`` of each basis in log scale beside the exact
``V*``, each panel titled with that data set's MSE; ``summary["mse"]`` is the mean over all
data sets (the book reports one data set: GGK 1.03e-2, OGK 1.19e-2, GLE 4.73e-4,
DW 5.00e-4, and says only GGK's greedy policy is optimal).
"""

from __future__ import annotations

import pathlib

import numpy as np
from statrl_drake.experiments import _ch3, stats

from statrl_drake.envs.gridworld import two_room_grid

NAME = "fig3_3"
REPRODUCES = "Figure 3.3: grid-world value functions of GGK, OGK, GLE, DW (log scale) and MSEs"

Config = _ch3.GridConfig


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _ch3.grid_trial(config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _ch3.grid_summary(config, trials)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    mdp = two_room_grid()
    v_star, _, _ = mdp.value_iteration()
    methods = list(config.methods)
    fig, axes = plt.subplots(1, len(methods) + 1, figsize=(3.3 * (len(methods) + 1), 3.3))
    vmin = -3.0
    im = _ch3.show_grid(axes[0], mdp, v_star, "optimal V* (log10)", log=True)
    im.set_clim(vmin, 0)
    for ax, method in zip(axes[1:], methods, strict=True):
        cell = trials[0]["methods"][method]
        title = (
            f"{_ch3.METHOD_LABELS[method]}\nMSE {cell['mse']:.2e} "
            f"(mean {summary['mse'][method]:.2e})"
        )
        im = _ch3.show_grid(ax, mdp, np.asarray(cell["values"]), title, log=True)
        im.set_clim(vmin, 0)
    fig.colorbar(im, ax=axes, shrink=0.7, label="log10 value (floor 1e-3)")
    fig.suptitle(
        f"Approximated values, data set 1 of {len(trials)}; mean MSE over all data sets in "
        "brackets",
        fontsize=10,
    )
    path = pathlib.Path(out_dir) / f"{NAME}.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return [path]
