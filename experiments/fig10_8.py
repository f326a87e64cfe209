"""Figure 10.8: IW-PGPE under sampling schedules, noisy 2-joint CB-i reaching.

§10.3.2.2. A budget of 50 real trajectories gathered in batches of k, 50 / k times, with
100 importance-weighted PGPE-OB updates after each batch. 10 runs. The book's reading: the
schedule 5 x 10 performs well (it is the one Figure 10.9 uses). Protocol:
:mod:`statrl_drake.experiments._humanoid10`.

Why 5 x 10 does not come out best here, measured by a reduction: ``statrl run fig10_8
--trials 2``, run from the campaign's commit (35bea81), so its runs are the first two of the
campaign's; 1,517 and 613 s wall at load average ~8-11. Its claim comes out "contradicted":
5 x 10 is below 1 x 50 by 0.41 +- 0.04. Test return (50 fresh trajectories) of the start
prior and of the final one, with the final prior's mean deviation, runs 1 / 2:

========  =======  =============  =============  ===========
schedule  updates  start          final          deviation
========  =======  =============  =============  ===========
1 x 50    5,000    -1.07 / -1.18  -0.87 / -0.57  0.67 / 0.52
5 x 10    1,000    -1.12 / -1.17  -1.24 / -1.03  1.55 / 0.79
10 x 5    500      -1.04 / -1.20  -1.09 / -1.16  0.44 / 0.68
25 x 2    200      -1.03 / -1.24  -0.95 / -1.09  0.92 / 0.95
50 x 1    100      -1.19 / -1.20  -0.77 / -1.06  0.67 / 0.86
========  =======  =============  =============  ===========

- little is learnt from 50 trajectories. The finals differ from their starts by -0.12 to
  +0.61. The "start" column is one and the same prior per run, scored five times: the
  test noise alone spreads it over 0.16 (run 1) and 0.07 (run 2). Figure 10.9's IW-PGPE
  (5 x 10, 10 runs, README) ends at -0.72 +- 0.08. On the same budget M-PGPE reaches +0.04
  to +0.08, with the 60-degree window.
- the one schedule clearly ahead is 1 x 50, in both runs (+0.20 and +0.61 over its start),
  and it makes the most updates. Every update is a step of fixed length (the normalised
  step, ``learning_rate`` 0.1), and 100 updates follow each batch. So 1 x 50 takes five
  times the steps of 5 x 10 and fifty times those of 50 x 1, from the same 50
  trajectories. Its mean curve over both runs is -1.12 at the start, -0.98 after 10
  trajectories, -0.86 after 20, -0.76 after 30 and -0.72 at the end.
- 5 x 10 is last in run 1 and second in run 2. In run 1 its prior widened (mean deviation
  1.0 to 1.55) while its test return fell.

- giving 5 x 10 as many updates as 1 x 50 closes most of the gap. With
  ``--set 'schedules=[5]' --set updates_per_batch=500`` (5,000 updates; same runs, same
  start priors; 96-115 s wall a run) 5 x 10 ends at -0.85 and -0.84 (from -1.07 and
  -1.18). That is 0.29 above its 100-update finals on average and 0.13 below 1 x 50's.

So the ranking follows mainly how many fixed-length updates a schedule makes, not how it
spreads the trajectories. The book states no step rule, and the schedules have not been
compared here under another one.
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
