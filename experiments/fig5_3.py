"""Figure 5.3: true generalisation error G and its reward-free estimate J vs the sampling
policy, on the 10-state chain walk (§5.1.5).

For each of the three evaluation policies (epsilon = 0.1 versions of ``RRRRRRRRRR``,
``RLLLLLRRRR``, ``LLLLRRRRRR``; the book's two 9-letter policies are read with a tenth
``R``) and each candidate ``k = 1..10`` (the epsilon = ``k / 10`` version of the same letters):
the mean and standard deviation over 100 trials of ``G_k`` (exact, from the MDP) and of
``J_k`` (5 reward-free draws of N = 10 episodes of T = 10). Protocol:
:mod:`statrl_drake.experiments._ch5`. The book's reading: J captures the trend of G for
all three policies (checked here by the rank correlation of the two mean profiles).
"""

from __future__ import annotations

import pathlib

import numpy as np
from statrl_drake.experiments import _ch5, stats

NAME = "fig5_3"
REPRODUCES = "Figure 5.3: G and J vs sampling-policy candidate k, chain walk, 3 evaluation policies"

Config = _ch5.DesignConfig


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _ch5.design_trial(config, seed)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _ch5.summarize_design(config, trials)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    k = np.arange(1, len(summary["epsilons"]) + 1)
    fig, axes = plt.subplots(1, 2, figsize=(10.4, 3.9))
    for ax, key, title in ((axes[0], "G", "true G"), (axes[1], "J", "estimate J")):
        for i, letters in enumerate(summary["policies"]):
            stats.errorbar(
                ax,
                k + 0.08 * (i - 1),
                summary[key][letters],
                summary[f"{key}_sd"][letters],
                label=f"pi{i + 1} = {letters}",
            )
        ax.set_xticks(k, [f"{e:g}" for e in summary["epsilons"]] if len(k) < 5 else k)
        ax.set_xlabel("sampling policy index k (epsilon = k / 10)")
        ax.set_ylabel(f"{title} (mean, sd)")
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Chain walk, N = {config.n_episodes}, T = {config.horizon}, {len(trials)} trials")
    path = pathlib.Path(out_dir) / f"{NAME}.png"
    stats.save_figure(fig, path)
    return [path]
