"""Figure 10.3: the bimodal transition of the continuous chain walk, estimated by LSCDE and GP.

§10.3.1.2. Both models are fitted to the budget of 20 random trajectories; the figure shows
p(s' | s, a) at a fixed action for the true dynamics and both estimates, and the summary the
mean held-out log-density of each on fresh transitions.
Protocol: :func:`statrl_drake.experiments._chain10.density_trial`.
"""

from __future__ import annotations

import pathlib

from statrl_drake.experiments import _chain10

NAME = "fig10_3"
REPRODUCES = "Figure 10.3: bimodal chain-walk transition vs its LSCDE and GP estimates"
VARIANT = "bimodal"


Config = _chain10.DensityConfig


def run_trial(config: Config, seed: int) -> dict:
    return _chain10.density_trial(VARIANT, config, seed)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _chain10.density_summary(trials)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = f"Continuous chain walk, {VARIANT}"
    return _chain10.density_plot(
        trials, config.action, title, pathlib.Path(out_dir) / "fig10_3.png"
    )
