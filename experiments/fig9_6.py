"""Figure 9.6: CB-i reaching with 2 degrees of freedom (right shoulder and elbow pitch).

§9.3.3.2. Four methods of ch. 9 learn a linear policy from ``N = 3`` new episodes of
``T = 100`` steps per iteration (gamma 0.9), the reuse methods reusing every past sample:
IW-REINFORCE-OB, NIW-PGPE-OB, PGPE-OB and IW-PGPE-OB; CMA-ES with the same episode budget is
an extra, outside line. 10 trials; the return of each is measured on 50 fresh test episodes.
The book's reading: IW-PGPE-OB improves fastest, PGPE-OB improves slowly, NIW-PGPE-OB falls
behind late. Policy and protocol details: :mod:`statrl_drake.experiments._reaching`.

The summary holds curves but no tested claims. The book's protocol has not been run here
yet: a run of all five methods draws 5 x (300 training + 11 x 50 test) = 4,250 episodes of
100 Drake steps, plus the importance weights of every reused episode at each update.

A probe (``statrl run fig9_6 --trials 3 --set n_iterations=50 --set test_episodes=10
--set 'methods=["niw_pgpe_ob","pgpe_ob","iw_pgpe_ob"]'``; 187-336 s wall a run at load
average ~11, about 1 CPU min) gave these test returns at iterations 0 / 50, runs 1-3:

- IW-PGPE-OB: -43.4 / -39.2, -43.2 / -40.0, -35.2 / -27.7;
- PGPE-OB: -43.2 / -41.1, -43.5 / -42.1, -41.3 / -30.4;
- NIW-PGPE-OB: -39.3 / -28.2, -44.1 / -42.1, -38.0 / -11.3.

IW-PGPE-OB ends above PGPE-OB in all three runs (+1.9, +2.1, +2.7), as in the book.
NIW-PGPE-OB ends above IW-PGPE-OB in two of the three (by 11.0 and 16.4), against the
book's reading. It is too early to call either way. IW-PGPE-OB's lead over PGPE-OB is
within the test noise of 10 episodes: at iteration 0 all three methods score the same
prior, and their scores differ by up to 6.1. NIW-PGPE-OB's lead is larger than that, but
it comes from 2 of 3 runs, and the book places NIW's fall "at the later iterations",
beyond these 50 updates. After 50 updates every
prior still has a mean deviation of 0.62-0.84 (1 at the start). Its mean policy alone
scores about the same as draws from it (IW-PGPE-OB run 1: -29.5 from the mean, -33.3 from
20 prior draws), so the exploration width does not hide what the means learned.

Settling it needs the default protocol (100 updates, 50 test episodes) with the 10 runs:
about 7x the probe's episodes a run, so an estimated 7-10 CPU min a run (not measured).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

from statrl_drake.experiments import _reaching

NAME = "fig9_6"
REPRODUCES = "Figure 9.6: CB-i 2-DOF reaching, IW-REINFORCE-OB / NIW-PGPE-OB / PGPE-OB / IW-PGPE-OB"
TASK = "humanoid_2dof"


@dataclass
class Config:
    """Settings of Figure 9.6 (defaults: the book's protocol)."""

    n_trials: int = 10
    """Independent runs (the book: 10)."""
    n_iterations: int = 100
    """Policy updates (the book discusses iteration 50; its axis is not in the text)."""
    n_episodes: int = 3
    """New episodes per iteration (N = 3)."""
    horizon: int = 100
    """Episode length T."""
    gamma: float = 0.9
    """Discount factor."""
    learning_rate: float = 0.1
    """Step length of the normalised gradient step (not given by the book; our choice)."""
    reuse: str | int | None = "all"
    """Samples reused by the reuse methods: all past ones (§9.3.3.1)."""
    test_episodes: int = 50
    """Fresh test episodes per evaluation."""
    test_every: int = 10
    """Evaluate every this many iterations (and at the end)."""
    cma_popsize: int = 6
    """CMA-ES candidates per generation."""
    methods: tuple[str, ...] = ("iw_reinforce_ob", "niw_pgpe_ob", "pgpe_ob", "iw_pgpe_ob", "cma_es")
    """Which methods to run."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self, n_trials=1, n_iterations=3, horizon=20, test_episodes=2, test_every=3
        )


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _reaching.run_trial(TASK, config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _reaching.summarize(config, trials)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = f"CB-i reaching, 2 DOF ({len(trials)} trials)"
    return _reaching.plot(config, summary, title, pathlib.Path(out_dir) / "fig9_6.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir) / "fig9_6.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final deterministic policy (``statrl record``)."""
    method = "iw_pgpe_ob" if "iw_pgpe_ob" in config.methods else config.methods[0]
    return _reaching.record_final(TASK, [trial], method, pathlib.Path(path))
