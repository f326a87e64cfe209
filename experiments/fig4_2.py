"""Figure 4.2: true generalisation error G and its 5-fold IWCV estimate against nu.

§4.2.4 and §4.3.2 on the 10-state chain walk: the AIW estimator of a random current policy
from episodes of a random sampling policy, for N = 10, 30, 50 episodes of T = 10 steps
(protocol: :mod:`statrl_drake.experiments._ch4`). The book's reading: for N = 50, G falls as nu
grows
(consistency wins); for N = 30 the best nu is about 0.7 and nu = 1 does poorly; for N = 10
the best is about 0.4 and nu = 1 is worse than nu = 0; the IWCV estimate follows G's trend.
The summary tests these on the runs: paired one-sided t-tests of G at the named nu, and the
Spearman correlation between the mean IWCV and mean G curves over nu.
"""

from __future__ import annotations

import pathlib

from statrl_drake.experiments import _ch4, stats

NAME = "fig4_2"
REPRODUCES = "Figure 4.2: true G and 5-fold IWCV estimate vs flattening nu, chain walk, N=10/30/50"

Config = _ch4.IllustrationConfig


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _ch4.illustration_trial(config, seed)


def summarize(config: Config, trials: list[dict]) -> dict:
    out = _ch4.summarize_illustration(config, trials)
    candidates = [
        _ch4.lower_g(config, trials, 50, 0.0, 1.0, "N=50: G at nu=1 below G at nu=0"),
        _ch4.lower_g(config, trials, 30, 1.0, 0.7, "N=30: G at nu=0.7 below G at nu=1"),
        _ch4.lower_g(config, trials, 30, 0.0, 0.7, "N=30: G at nu=0.7 below G at nu=0"),
        _ch4.lower_g(config, trials, 10, 1.0, 0.0, "N=10: G at nu=0 below G at nu=1"),
        _ch4.lower_g(config, trials, 10, 0.0, 0.4, "N=10: G at nu=0.4 below G at nu=0"),
        _ch4.lower_g(config, trials, 10, 1.0, 0.4, "N=10: G at nu=0.4 below G at nu=1"),
    ]
    candidates += [_ch4.trend_claim(out, n) for n in config.n_episodes]
    out["claims"] = [c for c in candidates if c is not None]
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    ns = summary["n_episodes"]
    fig, axes = plt.subplots(len(ns), 2, figsize=(9.0, 2.9 * len(ns)), squeeze=False)
    nus = [float(v) for v in summary["nus"]]
    for row, n in zip(axes, sorted(ns, reverse=True), strict=True):
        for ax, key, title in ((row[0], "G", "true G"), (row[1], "G_iwcv", "5-fold IWCV estimate")):
            mean = [summary[key][str(n)][k] for k in summary["nus"]]
            se = [summary[key + "_se"][str(n)][k] for k in summary["nus"]]
            ax.errorbar(nus, mean, yerr=se, marker="o", ms=3, capsize=2)
            ax.set_title(f"{title}, N = {n}")
            ax.set_xlabel("flattening parameter nu")
            ax.set_ylabel("generalisation error")
            ax.grid(alpha=0.3)
    fig.suptitle(f"AIW on the 10-state chain walk, T = {config.horizon}, {len(trials)} trials")
    return _ch4.save(fig, pathlib.Path(out_dir) / "fig4_2.png")
