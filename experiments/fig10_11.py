"""Figure 10.11: IW-PGPE under sampling schedules, noisy 9-joint CB-i reaching.

§10.3.2.3. A budget of 1,000 real trajectories gathered in batches of k, 1,000 / k times, with
100 importance-weighted PGPE-OB updates after each batch. 10 runs. The book's reading: the
schedule 5 x 10 performs well (it is the one Figure 10.9 uses). Protocol:
:mod:`statrl_drake.experiments._humanoid10`.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

from statrl_drake.experiments import _humanoid10, fig10_8

NAME = "fig10_11"
REPRODUCES = "Figure 10.11: IW-PGPE sampling schedules k x 1000/k, noisy 9-joint CB-i reaching"
TASK = "humanoid_9dof_noisy"
BOOK = {
    "claim": "gathering all k = 1000 trajectories at once is the best schedule",
    "best_schedule": "1000x1",
}


@dataclass
class Config(fig10_8.Config):
    """Settings of Figure 10.11: those of Figure 10.8 but for the fields below."""

    n_trials: int = 30
    """Runs (the book: 30)."""
    budget: int = 1000
    """Real trajectories."""
    schedules: tuple[int, ...] = (100, 250, 500, 1000)
    """Batch sizes k (the caption names 100 x 10 and the text 1000 x 1; 250, 500 ours)."""


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _humanoid10.schedule_trial(TASK, config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _humanoid10.summarize_schedules(config, trials, BOOK)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = f"IW-PGPE schedules, CB-i 9 joints, budget {config.budget} ({len(trials)} runs)"
    return _humanoid10.plot_schedules(config, summary, title, pathlib.Path(out_dir) / f"{NAME}.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir) / f"{NAME}.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final prior mean under the schedule with the best final
    mean of ``summary`` (the first schedule without one) (``statrl record``)."""
    return _humanoid10.record_schedule(TASK, config, trial, summary, pathlib.Path(path))
