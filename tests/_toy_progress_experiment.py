"""The toy experiment of tests/_toy_experiment.py, with a trial that reports its progress.

``run_trial(config, seed, progress=None)`` takes ``n_steps`` steps of ``step_sleep`` seconds
and calls ``progress(done, n_steps)`` after each (the runner's progress hook).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

from _toy_experiment import REPRODUCES, artifacts, plot, summarize  # noqa: F401
from _toy_experiment import run_trial as _toy_trial

NAME = "toy_progress"


@dataclass
class Config:
    """The toy's settings plus the reported steps."""

    n_trials: int = 3
    n_draws: int = 2
    sleep: float = 0.0
    side_log: str = ""
    nan_seeds: tuple[int, ...] = ()
    n_steps: int = 5
    """Progress reports per trial."""
    step_sleep: float = 0.02
    """Seconds between reports."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """The toy's trial, reporting ``n_steps`` steps of progress."""
    for step in range(config.n_steps):
        time.sleep(config.step_sleep)
        if progress is not None:
            progress(step + 1, config.n_steps)
    return _toy_trial(config, seed)
