"""Figure 5.4: the G obtained by active learning (AL, argmin J), passive learning (PL, the
evaluation policy samples) and the optimal choice (OPT, the trial's argmin G), §5.1.5.

The trials of :mod:`statrl_drake.experiments.fig5_3` (the same protocol and seeds),
summarised as box plots of the 5/25/50/75/95 % quantiles per evaluation policy. The book's
reading: AL compares favourably with PL (checked by a one-sided paired t-test of G_PL >
G_AL per policy).
"""

from __future__ import annotations

import pathlib

from statrl_drake.experiments import _ch5, fig5_3, stats

NAME = "fig5_4"
REPRODUCES = "Figure 5.4: box plots of G for AL (argmin J), PL (k = 1) and OPT, chain walk"

Config = fig5_3.Config
run_trial = fig5_3.run_trial
summarize = fig5_3.summarize


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    policies = summary["policies"]
    fig, axes = plt.subplots(1, len(policies), figsize=(3.6 * len(policies), 3.9), squeeze=False)
    for ax, letters in zip(axes[0], policies, strict=True):
        boxes = []
        for m in _ch5.G_METHODS:
            q = summary["G_quantiles"][letters][m]
            boxes.append(
                {
                    "label": m,
                    "whislo": q["5"],
                    "q1": q["25"],
                    "med": q["50"],
                    "q3": q["75"],
                    "whishi": q["95"],
                    "fliers": [],
                }  # fmt: skip
            )
        ax.bxp(boxes, showfliers=False)
        ax.set_title(letters, fontsize=9)
        ax.set_ylabel("generalisation error G")
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"G of AL, PL and OPT ({len(trials)} trials; whiskers 5 % and 95 %)")
    return [stats.save_figure(fig, pathlib.Path(out_dir) / f"{NAME}.png")]
