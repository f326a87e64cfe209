"""Fig. 6.6's comparison where LSPI does learn: the Drake swing-up pendulum (not in the book).

On this package's acrobot neither LSPI nor LAPI moves far from the random policy (see
``fig6_6`` and ``fig6_6_outliers``), so the chapter's claim about outliers cannot show there.
This experiment runs ``fig6_6``'s protocol — LSPI against LAPI, noise-free rewards against the
book's outliers (Laplacian, mean 0, standard deviation 2, on a reward with probability 0.1),
paired t-tests at 5 % — on the swing-up inverted pendulum of §4.5.1 instead, where LSPI with
the book's 16 kernels learns (``classic_lspi``): 10 training episodes of 100 steps a round, 20
test episodes of 100 steps, ``gamma = 0.95``, 10 rounds. The soft-max temperature is ``tau =
1 / l`` (``temperature="inverse"``): with §4.5.1's ``tau = l`` the policies grow more random
every round and the gains fall back after one or two rounds (``classic_lspi``'s docstring),
and the acrobot's ``eta = 10 - l + 1`` is meant for its reward scale. The rewards are the
pendulum's, ``cos`` of the angle from upright (between -1 and 1 a step), so the book's outliers
of standard deviation 2 are large against them: a hard test of the claim. ``--set
task=mountain_car`` runs the mountain car of §4.5.2 with its kernels.

Cost: 11 x (10 x 100 + 20 x 100) simulated steps per method and reward model, and LAPI's
linear programs of 1,000 rows by 48 columns: well under a CPU minute a run.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

from statrl_drake.experiments import fig6_6

NAME = "fig6_6_pendulum"
REPRODUCES = (
    "Fig. 6.6 variant (§6.3 on §4.5.1's task, not in the book): LSPI vs LAPI with and without "
    "the book's reward outliers on the Drake swing-up pendulum, where LSPI learns"
)


@dataclass
class Config(fig6_6.Config):
    """Fig. 6.6's protocol on the pendulum (the sizes of §4.5.1)."""

    n_episodes: int = 10
    """Training episodes per round (§4.5.1)."""
    horizon: int = 100
    """Training episode length (§4.5.1)."""
    test_episodes: int = 20
    """Test episodes per evaluated policy."""
    test_horizon: int = 100
    """Test episode length."""
    task: str = "pendulum"
    """``"pendulum"`` or ``"mountain_car"`` (their kernels of §4.5)."""
    temperature: str = "inverse"
    """``tau = 1 / l`` (see the module docstring); ``"book"`` for the acrobot's schedule."""


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Both methods in both reward models (see :func:`fig6_6.run_trial`)."""
    return fig6_6.run_trial(config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    """As :func:`fig6_6.summarize`."""
    return fig6_6.summarize(config, trials)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = "Fig. 6.6 protocol"
    return [fig6_6.plot_curves(summary, pathlib.Path(out_dir) / f"{NAME}.png", title)]


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """Meshcat HTML of trial 0's LSPI and LAPI policies under the outliers."""
    return fig6_6.artifacts(config, trials, summary, out_dir)


record = fig6_6.record
