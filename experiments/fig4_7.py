"""Figure 4.7: SRPI on the swing-up inverted pendulum (Drake cart-pole), §4.5.1.

The Drake cart-pole (``systems/cartpole.yaml``: 8 kg cart, 2 kg pole of 0.5 m, +-50 N or
coasting, decisions every 0.1 s, uniform start over the book's state box, reward cos of the
next angle), the book's 48 basis functions (16 Gaussian kernels, sigma = pi, over
{0, 2pi/3, 4pi/3, 2pi} x {-3pi, -pi, pi, 3pi}, copied over the 3 actions), N = 10 episodes
of T = 100 steps per round, gamma 0.95, Gibbs improvement with tau = L, 20 runs (protocol:
:mod:`statrl_drake.experiments._ch4`). Performance: the mean discounted return of 20 test episodes
(the
same start states for every policy of a run). The book's reading: SRPI keeps improving over
all rounds while nu = 0 and nu = 1 stop after the middle ones; IWCV's nu rises quickly and
then stays at medium values. Writes Meshcat recordings of run 0's final SRPI and nu = 1
policies (Figures 4.8 and 4.9).
"""

from __future__ import annotations

import pathlib

from statrl_drake.experiments import _ch4, stats

NAME = "fig4_7"
REPRODUCES = "Figure 4.7: SRPI vs nu=0 and nu=1 on the Drake swing-up pendulum; chosen nu; Meshcat"

Config = _ch4.DrakeSRPIConfig


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _ch4.drake_srpi_trial(config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _ch4.summarize_drake(config, trials, config.task)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return plot_task(config, trials, summary, out_dir, NAME, "Swing-up pendulum (Drake)")


def plot_task(config, trials, summary, out_dir, name: str, title: str) -> list:
    plt = stats.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10.4, 3.9))
    _ch4.plot_returns(
        axes[0],
        summary,
        summary["methods"],
        "(a) performance",
        f"discounted return (gamma {config.gamma:g}, T = {config.horizon})",
    )
    if "nu_mean" in summary:
        _ch4.plot_nu(axes[1], summary, "(b) nu chosen by IWCV in SRPI")
    fig.suptitle(f"{title}, N = {config.n_per_round} per round, {len(trials)} runs")
    return _ch4.save(fig, pathlib.Path(out_dir) / f"{name}.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return _ch4.record_policies(config, trials, out_dir, NAME)


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final SRPI and nu = 1 policies (``statrl record``)."""
    return _ch4.record_trial(config, trial, path)
