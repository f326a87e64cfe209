"""Figure 10.7: IW-PGPE sampling schedules, continuous chain walk, bimodal transitions.

§10.3.1.3. The budget of 20 real trajectories is gathered k at a time, 20 / k times, and
after every batch the prior makes 100 importance-weighted PGPE-OB updates on all the
trajectories so far. The book's reading: the schedule matters a lot, and gathering all
k = 20 at once is best. Protocol: :mod:`statrl_drake.experiments._chain10` (``ScheduleConfig``).
"""

from __future__ import annotations

import pathlib

from statrl_drake.experiments import _chain10

NAME = "fig10_7"
REPRODUCES = (
    "Figure 10.7: IW-PGPE sampling schedules k x 20/k, continuous chain walk, bimodal transitions"
)
VARIANT = "bimodal"
BOOK_READING = (
    "the performance depends heavily on the schedule; gathering k = 20 trajectories at once "
    "(20x1) is the best choice"
)


Config = _chain10.ScheduleConfig


def run_trial(config: Config, seed: int) -> dict:
    return _chain10.schedule_trial(VARIANT, config, seed)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _chain10.schedule_summary(config, trials, BOOK_READING)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = f"IW-PGPE sampling schedules, {VARIANT} transitions ({len(trials)} runs)"
    return _chain10.schedule_plot(summary, title, pathlib.Path(out_dir) / "fig10_7.png")
