"""Figure 9.9: CB-i reaching with all 9 degrees of freedom, plain vs truncated IW-PGPE-OB.

§9.3.3.3. The target is out of reach of the right arm alone. IW-PGPE-OB reuses only the
samples of the last 5 iterations; the truncated version caps the importance weights at
``w = min(w, 2)`` (Wawrzynski 2009). ``N = 3`` new episodes of ``T = 100`` steps per
iteration, 400 iterations, 10 trials, returns on 50 fresh test episodes. The book's reading:
the truncated version performs best. Policy details: :mod:`statrl_drake.experiments._reaching`.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

from statrl_drake.experiments import _reaching

NAME = "fig9_9"
REPRODUCES = "Figure 9.9: CB-i 9-DOF reaching, IW-PGPE-OB vs truncated IW-PGPE-OB"
TASK = "humanoid_9dof"


@dataclass
class Config:
    """Settings of Figure 9.9 (defaults: the book's protocol)."""

    n_trials: int = 10
    """Independent runs."""
    n_iterations: int = 400
    """Policy updates (the book shows the policy at iteration 400)."""
    n_episodes: int = 3
    """New episodes per iteration."""
    horizon: int = 100
    """Episode length T."""
    gamma: float = 0.9
    """Discount factor."""
    learning_rate: float = 0.1
    """Step length of the normalised gradient step (not given by the book; our choice)."""
    reuse: str | int | None = 5
    """Reuse the samples of the last 5 iterations (§9.3.3.3)."""
    test_episodes: int = 50
    """Fresh test episodes per evaluation."""
    test_every: int = 20
    """Evaluate every this many iterations (and at the end)."""
    cma_popsize: int = 6
    """CMA-ES candidates per generation (only if "cma_es" is in methods)."""
    methods: tuple[str, ...] = ("iw_pgpe_ob", "iw_pgpe_ob_truncated")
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
    title = f"CB-i reaching, 9 DOF ({len(trials)} trials)"
    return _reaching.plot(config, summary, title, pathlib.Path(out_dir) / "fig9_9.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir) / "fig9_9.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final deterministic policy (``statrl record``)."""
    method = config.methods[-1]
    return _reaching.record_final(TASK, [trial], method, pathlib.Path(path))
