"""Figure 4.4: SRPI against fixed nu = 0 and nu = 1 on the 10-state chain walk.

§4.4.2 (protocol: :mod:`statrl_drake.experiments._ch4`): N = 5 or 10 episodes of T = 10 steps per
round, three Gaussian kernels at random states, Gibbs improvement with tau = 2L, 30 runs.
The book's reading: SRPI learns stably and fastest, nu = 0 saturates early, nu = 1 improves
but lags behind SRPI. The summary tests SRPI's final and mean-over-rounds returns against
each fixed nu (paired one-sided t-tests) and whether each learner still improves after the
middle round. Figure 4.5 (the chosen nu) is the same run: ``statrl run fig4_5``.
"""

from __future__ import annotations

import pathlib

from statrl_drake.experiments import _ch4, stats

NAME = "fig4_4"
REPRODUCES = "Figure 4.4: SRPI vs nu=0 and nu=1, return vs total episodes, chain walk, N=5/10"

Config = _ch4.ChainSRPIConfig


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _ch4.chain_srpi_trial(config, seed)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _ch4.summarize_chain(config, trials)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    ns = summary["n_per_round"]
    fig, axes = plt.subplots(1, len(ns), figsize=(5.2 * len(ns), 3.9), squeeze=False)
    for ax, n in zip(axes[0], ns, strict=True):
        part = {k: summary[k][str(n)] for k in ("returns", "returns_se", "total_episodes")}
        _ch4.plot_returns(
            ax,
            part,
            summary["methods"],
            f"N = {n} episodes per round",
            f"expected discounted return (T = {config.horizon})",
        )
    fig.suptitle(f"Sample-reuse policy iteration, chain walk, {len(trials)} runs")
    return _ch4.save(fig, pathlib.Path(out_dir) / "fig4_4.png")
