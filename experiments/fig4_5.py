"""Figure 4.5: the flattening parameter SRPI chose by IWCV, per round, on the chain walk.

The run of Figure 4.4 (:mod:`statrl_drake.experiments.fig4_4`: same config, trials and summary; the
seeds give identical numbers), plotted as the mean nu chosen against the total number of
episodes. The book's reading: nu rises while the return rises quickly (up to 15 episodes
for N = 5, 30 for N = 10) and falls once the policy has converged.
"""

from __future__ import annotations

import pathlib

from statrl_drake.experiments import _ch4, fig4_4, stats

NAME = "fig4_5"
REPRODUCES = "Figure 4.5: flattening nu chosen by IWCV in SRPI per round, chain walk, N=5/10"

Config = fig4_4.Config
run_trial = fig4_4.run_trial
summarize = fig4_4.summarize


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    ns = summary["n_per_round"]
    fig, axes = plt.subplots(1, len(ns), figsize=(5.2 * len(ns), 3.9), squeeze=False)
    for ax, n in zip(axes[0], ns, strict=True):
        part = {k: summary[k][str(n)] for k in ("nu_mean", "nu_se", "total_episodes")}
        _ch4.plot_nu(ax, part, f"N = {n} episodes per round")
    fig.suptitle(f"SRPI's flattening parameter, chain walk, {len(trials)} runs")
    return [stats.save_figure(fig, pathlib.Path(out_dir) / "fig4_5.png")]
