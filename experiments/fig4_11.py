"""Figure 4.11: SRPI on the mountain car (Drake), §4.5.2.

The Drake mountain car (``systems/mountain_car.yaml``: 0.2 kg car on the sin(3x) track,
friction 0.3, forces +-0.2 or 0, decisions every 0.1 s, reward 1 at x >= 0.5 else -0.01),
the book's 36 basis functions (12 Gaussian kernels, sigma = 1, over
{-1.2, 0.35, 0.5} x {-1.5, -0.5, 0.5, 1.5}, copied over the 3 actions), otherwise the
pendulum's setup (:mod:`statrl_drake.experiments.fig4_7`): N = 10, T = 100, gamma 0.95,
tau = L, 20 runs. The book's reading: SRPI and nu = 1 behave as on the pendulum, nu = 0
does relatively well here; IWCV's nu rises at first, then falls and stays small. Writes
Meshcat recordings of run 0's final SRPI and nu = 1 policies (Figure 4.12).
"""

from __future__ import annotations

import dataclasses
import pathlib

from statrl_drake.experiments import fig4_7

NAME = "fig4_11"
REPRODUCES = "Figure 4.11: SRPI vs nu=0 and nu=1 on the Drake mountain car; chosen nu; Meshcat"


@dataclasses.dataclass
class Config(fig4_7.Config):
    """Settings of Figure 4.11 (defaults: the book's protocol)."""

    task: str = "mountain_car"
    """The Drake mountain car."""


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return fig4_7.run_trial(config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return fig4_7.summarize(config, trials)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return fig4_7.plot_task(config, trials, summary, out_dir, NAME, "Mountain car (Drake)")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return fig4_7.record_policies(config, trials, out_dir, NAME)


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final SRPI and nu = 1 policies (``statrl record``)."""
    return fig4_7.record_trial(config, trial, path)
