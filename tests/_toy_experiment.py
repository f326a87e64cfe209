"""A toy experiment following the runner's protocol, for the runner and CLI tests.

Each trial draws a few normal numbers from its seed, optionally sleeps, and optionally appends
its seed to a side log (so a test can tell which trials were actually computed). Seeds listed
in ``nan_seeds`` return a NaN. Seeds listed in the environment variable ``STATRL_TOY_FAIL_SEEDS``
(comma-separated) raise: failures are kept out of the config so that a test can rerun the same
config without them and check that only the failed trials are computed.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import time
from dataclasses import dataclass

import numpy as np

NAME = "toy"
REPRODUCES = "Nothing: a toy experiment for the runner's tests"
FAIL_SEEDS_VARIABLE = "STATRL_TOY_FAIL_SEEDS"


@dataclass
class Config:
    """The toy's settings."""

    n_trials: int = 6
    """Number of trials."""
    n_draws: int = 3
    """Normal draws per trial."""
    sleep: float = 0.0
    """Seconds each trial sleeps (to be killed half way in the resume test)."""
    side_log: str = ""
    """If set, each computed trial appends its seed to this file."""
    nan_seeds: tuple[int, ...] = ()
    """Seeds whose trial returns NaN."""

    def quick(self) -> Config:
        """Two trials, one draw."""
        return dataclasses.replace(self, n_trials=2, n_draws=1)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Draw ``n_draws`` standard normals from ``seed``."""
    if str(seed) in os.environ.get(FAIL_SEEDS_VARIABLE, "").split(","):
        raise RuntimeError(f"toy failure for seed {seed}")
    time.sleep(config.sleep)
    draws = np.random.default_rng(seed).normal(size=config.n_draws)
    if config.side_log:
        with open(config.side_log, "a") as handle:
            handle.write(f"{seed}\n")
            handle.flush()
            os.fsync(handle.fileno())
    mean = float("nan") if seed in config.nan_seeds else draws.mean()
    return {"seed": seed, "draws": draws, "mean": mean}


def summarize(config: Config, trials: list[dict]) -> dict:
    """Mean and count of the trial means."""
    means = [trial["mean"] for trial in trials]
    return {"n": len(trials), "mean_of_means": float(np.mean(means)), "means": means}


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """A bar chart of the trial means."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3, 2))
    ax.bar(range(len(trials)), summary["means"])
    path = out_dir / "toy.png"
    fig.savefig(path)
    plt.close(fig)
    return [path]


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """A text file listing the seeds."""
    path = out_dir / "seeds.txt"
    path.write_text("".join(f"{trial['seed']}\n" for trial in trials))
    return [path]
