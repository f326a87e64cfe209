"""Figure 3.4: the greedy policies of GGK, OGK, GLE and DW on the two-room grid world.

Same runs as :mod:`statrl_drake.experiments.fig3_3` (protocol in
:mod:`statrl_drake.experiments._ch3`). The figure draws the first data set's greedy action
in every state, red where it is not optimal; ``summary["optimal_fraction"]`` is the mean
fraction of states with an optimal action, ``optimal_policy_rate`` the fraction of data
sets whose policy is optimal everywhere. The book: only GGK's policy is optimal; OGK errs
along the partition (``x = 10, y = 2..9``), GLE and DW elsewhere.
"""

from __future__ import annotations

import pathlib

import numpy as np
from statrl_drake.experiments import _ch3, stats

from statrl_drake.envs.gridworld import two_room_grid

NAME = "fig3_4"
REPRODUCES = "Figure 3.4: grid-world greedy policies of GGK, OGK, GLE, DW; optimal fractions"

Config = _ch3.GridConfig

_ARROWS = {0: (0.0, -1.0), 1: (0.0, 1.0), 2: (1.0, 0.0), 3: (-1.0, 0.0)}  # N S E W in (x, y)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _ch3.grid_trial(config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _ch3.grid_summary(config, trials)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    mdp = two_room_grid()
    mask = mdp.optimal_action_mask()
    methods = list(config.methods)
    fig, axes = plt.subplots(1, len(methods), figsize=(3.6 * len(methods), 3.6))
    xy = mdp.coordinates
    for ax, method in zip(np.atleast_1d(axes), methods, strict=True):
        greedy = np.asarray(trials[0]["methods"][method]["greedy"])
        good = mask[np.arange(mdp.n_states), greedy]
        d = np.array([_ARROWS[int(a)] for a in greedy])
        ax.set_xlim(0.5, mdp.shape[1] + 0.5)
        ax.set_ylim(mdp.shape[0] + 0.5, 0.5)
        ax.set_aspect("equal")
        _ch3.draw_walls(ax, mdp)
        for ok, color in ((True, "tab:blue"), (False, "tab:red")):
            sel = good == ok
            ax.quiver(
                xy[sel, 0] - 0.3 * d[sel, 0], xy[sel, 1] - 0.3 * d[sel, 1],
                d[sel, 0], -d[sel, 1], color=color, scale=28, width=0.006,
            )  # fmt: skip
        ax.set_title(
            f"{_ch3.METHOD_LABELS[method]}\noptimal in {good.mean():.1%} of states "
            f"(mean {summary['optimal_fraction'][method]:.1%})",
            fontsize=9,
        )
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    fig.suptitle(
        f"Greedy policies, data set 1 of {len(trials)} (red: not optimal); mean over all in "
        "brackets",
        fontsize=10,
    )
    return _ch3.save(fig, pathlib.Path(out_dir) / f"{NAME}.png")
