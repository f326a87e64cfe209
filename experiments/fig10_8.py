"""Figure 10.8: IW-PGPE under sampling schedules, noisy 2-joint CB-i reaching.

§10.3.2.2. A budget of 50 real trajectories gathered in batches of k, 50 / k times, with
100 importance-weighted PGPE-OB updates after each batch. 10 runs. The book's reading: the
schedule 5 x 10 performs well (it is the one Figure 10.9 uses). Protocol:
:mod:`statrl_drake.experiments._humanoid10`.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

from statrl_drake.experiments import _humanoid10

NAME = "fig10_8"
REPRODUCES = "Figure 10.8: IW-PGPE sampling schedules k x 50/k, noisy 2-joint CB-i reaching"
TASK = "humanoid_2dof_noisy"
BOOK = {
    "claim": "gathering k = 5 trajectories 10 times performs well (the best schedule, §10.3.2.2)",
    "best_schedule": "5x10",
}


@dataclass
class Config:
    """Settings of Figure 10.8."""

    n_trials: int = 10
    """Runs (the book: 10)."""
    budget: int = 50
    """Real trajectories."""
    schedules: tuple[int, ...] = (1, 5, 10, 25, 50)
    """Batch sizes k (the caption names 5 x 10; the others are ours)."""
    horizon: int = 100
    gamma: float = 0.9
    learning_rate: float = 0.1
    """Normalised step length (our choice)."""
    updates_per_batch: int = 100
    """Updates after each batch (the book: 100)."""
    test_episodes: int = 50
    """Fresh real trajectories per evaluation (after every batch)."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_trials=1,
            budget=4,
            schedules=(2, 4),
            horizon=20,
            updates_per_batch=2,
            test_episodes=2,
        )


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _humanoid10.schedule_trial(TASK, config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _humanoid10.summarize_schedules(config, trials, BOOK)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = f"IW-PGPE schedules, CB-i 2 joints, budget {config.budget} ({len(trials)} runs)"
    return _humanoid10.plot_schedules(config, summary, title, pathlib.Path(out_dir) / f"{NAME}.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir) / f"{NAME}.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final prior mean under the schedule with the best final
    mean of ``summary`` (the first schedule without one) (``statrl record``)."""
    return _humanoid10.record_schedule(TASK, config, trial, summary, pathlib.Path(path))
