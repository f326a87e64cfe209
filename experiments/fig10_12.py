"""Figure 10.12: M-PGPE (LSCDE / GP) vs IW-PGPE on the noisy 9-joint CB-i reaching task.

§10.3.2.3. A budget of 1,000 real trajectories (T = 100, gamma 0.9), the target far to the
left. M-PGPE (LSCDE) gathers all 1,000 at first with the book's random scheme (100,000
transitions), fits LSCDE with 5,000 centres, and makes PGPE-OB updates on 1,000 + 1,000
artificial trajectories each; IW-PGPE gathers all 1,000 at once (the schedule of Figure
10.11) with 100 updates after it. 30 runs. The book's reading: M-PGPE (LSCDE) tends to beat
IW-PGPE. LSCDE is fitted to ``fit_samples`` transitions drawn from the 100,000 (its
cross-validation would otherwise hold a 100,000 x 5,000 kernel matrix per width). Protocol
and choices: :mod:`statrl_drake.experiments._humanoid10`. Also writes a Meshcat recording of the
learned
reach.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

from statrl_drake.experiments import _humanoid10, fig10_9

NAME = "fig10_12"
REPRODUCES = "Figure 10.12: M-PGPE (LSCDE) vs IW-PGPE, noisy 9-joint CB-i reaching"
TASK = "humanoid_9dof_noisy"
BOOK = {
    "claim": "M-PGPE(LSCDE) tends to outperform IW-PGPE",
    "reach": "the M-PGPE(LSCDE) policy of the 1000th update reaches the target in 14 steps",
}
CLAIMS = (("m_pgpe_lscde", "iw_pgpe", "M-PGPE(LSCDE) ends above IW-PGPE"),)


@dataclass
class Config(fig10_9.Config):
    """Settings of Figure 10.12: those of Figure 10.9 but for the fields below."""

    n_trials: int = 30
    """Runs (the book: 30)."""
    budget: int = 1000
    """Real trajectories (N = 1000)."""
    n_iterations: int = 1000
    """M-PGPE updates (the book's example policy is that of update 1000)."""
    iw_k: int = 1000
    """IW-PGPE batch size k (the book: 1000 x 1)."""
    lscde_centers: int = 5000
    """LSCDE kernel centres (the book: 5,000)."""
    test_every: int = 50
    """Evaluate M-PGPE every this many updates (IW-PGPE after every batch)."""
    methods: tuple[str, ...] = ("m_pgpe_lscde", "iw_pgpe")
    """Which methods to run (the figure has no GP line)."""
    fit_samples: int = 10000
    """Transitions LSCDE is fitted to, drawn from the budget's 100,000 (our choice)."""

    def quick(self) -> Config:
        return dataclasses.replace(super().quick(), fit_samples=60)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _humanoid10.run_trial(TASK, config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _humanoid10.summarize_methods(config, trials, BOOK, CLAIMS)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = (
        f"CB-i 9 joints, bimodal noise, budget {config.budget} ({len(trials)} runs)\n"
        f"M-PGPE: {fig10_9.scheme_label(config)}"
    )
    return _humanoid10.plot_methods(config, summary, title, pathlib.Path(out_dir) / f"{NAME}.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir) / f"{NAME}.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final prior mean under the first method (``statrl record``)."""
    return _humanoid10.record_final(TASK, trial[config.methods[0]]["final"], pathlib.Path(path))
