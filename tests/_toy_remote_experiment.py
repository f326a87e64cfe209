"""The toy experiment of tests/_toy_experiment.py for trials that run in other processes.

Besides the toy's draws, a trial reports ``n_steps`` steps of progress and returns the number
of threads its BLAS library may use (the runner limits it to one on every backend). Seeds
listed in the file ``fail_file`` (one per line; the file may be absent) raise: unlike an
environment variable, a file is seen by workers that were started before it was written, so
a test can make trials fail in one run and succeed in the next with the same config.
Seeds in ``crash_seeds`` end their process at once, as a crash in native code would.
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass

from _toy_experiment import REPRODUCES, artifacts, plot, summarize  # noqa: F401
from _toy_experiment import run_trial as _toy_trial
from threadpoolctl import threadpool_info

NAME = "toy_remote"


@dataclass
class Config:
    """The toy's settings, reported steps and a file of failing seeds."""

    n_trials: int = 4
    n_draws: int = 2
    sleep: float = 0.0
    side_log: str = ""
    nan_seeds: tuple[int, ...] = ()
    n_steps: int = 3
    """Progress reports per trial."""
    step_sleep: float = 0.0
    """Seconds between reports."""
    fail_file: str = ""
    """If set, the seeds listed in this file raise."""
    crash_seeds: tuple[int, ...] = ()
    """Seeds whose trial kills its process (``os._exit``), as a segfault would."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """The toy's trial, after ``n_steps`` progress reports; with its BLAS thread limit."""
    if seed in config.crash_seeds:
        os._exit(3)
    if config.fail_file and os.path.exists(config.fail_file):
        with open(config.fail_file) as handle:
            if str(seed) in handle.read().split():
                raise RuntimeError(f"toy failure for seed {seed}")
    for step in range(config.n_steps):
        time.sleep(config.step_sleep)
        if progress is not None:
            progress(step + 1, config.n_steps)
    out = _toy_trial(config, seed)
    blas = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
    out["blas_threads"] = max(blas) if blas else None
    return out
