"""Figure 4.3: true generalisation error of NIW, PIW and AIW+IWCV against N.

§4.3.2 on the 10-state chain walk (the trials of :mod:`statrl_drake.experiments.fig4_2`):
nu = 0, nu = 1, and nu chosen from {0, 0.1, ..., 1} by 5-fold IWCV in each trial. The book's
reading: NIW stops improving from N = 30 on (its bias), PIW is worse than NIW for N <= 20
(its variance), and AIW+IWCV is best or comparable at every N. The summary tests, per N,
AIW+IWCV against each (paired one-sided t-tests of G; "best or comparable" means no method
is significantly better) and PIW against NIW.
"""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
from statrl_drake.experiments import fig4_2, stats

NAME = "fig4_3"
REPRODUCES = "Figure 4.3: true G of NIW, PIW and AIW+IWCV vs number of episodes, chain walk"


@dataclasses.dataclass
class Config(fig4_2.Config):
    """Settings of Figure 4.3 (defaults: the book's protocol)."""

    n_episodes: tuple[int, ...] = (10, 20, 30, 40, 50)
    """Training set sizes N."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2, n_episodes=(10, 20), nus=(0.0, 0.5, 1.0))


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return fig4_2.run_trial(config, seed)


def summarize(config: Config, trials: list[dict]) -> dict:
    """``G`` / ``G_iwcv`` keyed by N then method (``niw``, ``piw``, ``aiw_iwcv``: for the
    latter IWCV's smallest estimate); the per-nu tables of Figure 4.2 as ``G_nu`` and
    ``G_iwcv_nu``."""
    out = fig4_2.tables(config, trials)
    out["G_nu"], out["G_nu_se"] = out.pop("G"), out.pop("G_se")
    out["G_iwcv_nu"], out["G_iwcv_nu_se"] = out.pop("G_iwcv"), out.pop("G_iwcv_se")
    out["G"], out["G_se"] = out.pop("G_methods"), out.pop("G_methods_se")
    out["G_iwcv"] = {}
    nus = list(config.nus)
    for n in config.n_episodes:
        scores = np.array([t[str(n)]["G_iwcv"] for t in trials])
        per = {"aiw_iwcv": float(scores.min(axis=1).mean())}
        if 0.0 in nus:
            per["niw"] = float(scores[:, nus.index(0.0)].mean())
        if 1.0 in nus:
            per["piw"] = float(scores[:, nus.index(1.0)].mean())
        out["G_iwcv"][str(n)] = {m: per[m] for m in fig4_2.G_METHODS if m in per}
    claims = []
    for n in config.n_episodes:
        per = fig4_2.method_values(config, trials, n)
        negated = {m: (-np.asarray(v)).tolist() for m, v in per.items()}
        test = stats.best(negated, "aiw_iwcv", f"N={n}: AIW+IWCV has the lowest G")
        test["best_or_comparable"] = test["verdict"] != "contradicted"
        claims.append(test)
        if n <= 20 and "piw" in per and "niw" in per:
            claims.append(
                stats.paired(per["piw"], per["niw"], f"N={n}: PIW's G above NIW's", "piw", "niw")
            )
    out["claims"] = claims
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ns = summary["n_episodes"]
    for m in fig4_2.G_METHODS:
        if m not in summary["G"][str(ns[0])]:
            continue
        mean = [summary["G"][str(n)][m] for n in ns]
        se = [summary["G_se"][str(n)][m] for n in ns]
        stats.errorbar(ax, ns, mean, se, label=fig4_2.G_LABELS[m])
    ax.set_xlabel("number of episodes N")
    ax.set_ylabel("true generalisation error G")
    ax.set_title(f"Chain walk, T = {config.horizon}, {len(trials)} trials")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return [stats.save_figure(fig, pathlib.Path(out_dir) / "fig4_3.png")]
