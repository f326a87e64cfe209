"""Figure 5.7: active vs passive policy iteration on the Drake ball-batting robot (§5.3).

The task :class:`~statrl_drake.drake.ball_batting.BallBatting` (two-link arm, ball on a pin,
7.5 ms contact-resolved steps, a decision every 10 steps, torques (50, -35) / (-50, 10) N m
with noise of variance 3, reward the carry at the first contact), its 110 bases (54
Gaussian centres, tau = 3 pi / 2, and a constant, per action), start (pi/4, 0, 0, 0), T = 10,
gamma = 1, L = 7 rounds of sample-reuse policy iteration (nu by 5-fold IWCV),
epsilon-greedy with 0.15 / l, the initial policy greedy in ``Q-hat_0 = sum_b phi_b``.
"Decreasing N": (10, 10, 7, 7, 7, 4, 4) episodes per round; "fixed N": 7 per round. AL
samples each round with the least-J candidate among epsilon = 0.15 / l + {0, 0.15, 0.5,
0.85} (J averaged over 5 reward-free draws of the round's N episodes per candidate); PL with
the current policy (loop: :func:`~statrl_drake.value.active.active_policy_iteration`,
driver: :func:`statrl_drake.experiments._ch5.run_strategies`).

Performance, as the book defines it for this task: the sum of the rewards of 20 test
episodes of 10 steps of the policy after each round (so 20 x the mean carry), the same test
seeds for every policy of a trial. The book runs 500 trials and claims AL beats PL after the
7th round for "decreasing N" (t-test at 1 %); tested here by a one-sided paired t-test.

Cost. A trial simulates about 2,700 episodes (AL's reward-free draws are 80 % of them):
measured cost and the command of a full run are in the README's and the benchmark's notes
(``python -m statrl_drake.experiments.bench.bench_ball_batting``).
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _ch5

NAME = "fig5_7"
REPRODUCES = (
    "Figure 5.7: active vs passive policy iteration, decreasing / fixed N, Drake ball batting"
)


@dataclass
class Config:
    """Settings of Figure 5.7 (defaults: the book's protocol)."""

    n_trials: int = 500
    """Independent trials (the book: 500)."""
    decreasing: tuple[int, ...] = (10, 10, 7, 7, 7, 4, 4)
    """Episodes per round of the "decreasing N" strategy."""
    fixed: tuple[int, ...] = (7, 7, 7, 7, 7, 7, 7)
    """Episodes per round of the "fixed N" strategy."""
    horizon: int = 10
    """Decisions per episode T."""
    gamma: float = 1.0
    """Discount factor."""
    test_episodes: int = 20
    """Test episodes per evaluated policy (the performance sums their rewards)."""
    epsilon: float = 0.15
    """Round l's evaluation policy is epsilon-greedy with ``epsilon / l``."""
    n_draws: int = 5
    """Reward-free draws J is averaged over."""
    nus: tuple[float, ...] = tuple(round(0.1 * i, 1) for i in range(11))
    """IWCV's flattening candidates (SRPI)."""
    n_folds: int = 5
    """Folds of IWCV."""
    methods: tuple[str, ...] = _ch5.PI_METHODS
    """``AL`` (active) and ``PL`` (passive)."""
    record: bool = True
    """Meshcat recordings of trial 0's final AL and PL policies ("decreasing N")."""
    record_horizon: int = 20
    """Decisions recorded (beyond T, so the ball's flight is seen to its landing)."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_trials=1,
            decreasing=(3, 2),
            fixed=(2, 2),
            test_episodes=2,
            n_draws=1,
            nus=(1.0,),
            n_folds=2,
            record_horizon=10,
        )


@functools.lru_cache(maxsize=1)
def env():
    """The ball-batting env (one diagram per process)."""
    from statrl_drake.drake import make_env

    return make_env("ball_batting")


def run_trial(config: Config, seed: int, progress=None) -> dict:
    task = env()
    rng = np.random.default_rng(seed)
    collect_seeds = [int(v) for v in rng.integers(2**63, size=2)]
    test_seed = int(rng.integers(2**63))

    def make_collect(strategy):
        collect_rng = np.random.default_rng(collect_seeds[_ch5.STRATEGIES.index(strategy)])
        return lambda policy, n: task.rollout(policy, n, config.horizon, collect_rng)

    def evaluate(policy):
        test = task.rollout(
            policy, config.test_episodes, config.horizon, np.random.default_rng(test_seed)
        )
        return float(np.sum(test.returns(config.gamma)))

    return _ch5.run_strategies(
        config, seed, task.book_features(), config.gamma, make_collect, evaluate, progress
    )


def summarize(config: Config, trials: list[dict]) -> dict:
    out = _ch5.summarize_pi(config, trials)
    out["performance"] = f"sum of rewards over {config.test_episodes} test episodes"
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return _ch5.plot_pi(
        summary,
        f"Ball batting (Drake): AL (solid) vs PL (dotted), {len(trials)} trials",
        f"sum of carries over {config.test_episodes} test episodes [m]",
        pathlib.Path(out_dir) / f"{NAME}.png",
    )


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    if not config.record:
        return []
    return record(config, trials[0], summary, pathlib.Path(out_dir) / f"{NAME}.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final AL and PL policies of "decreasing N" (Figs. 5.8,
    5.9): ``<stem>_AL.html`` and ``<stem>_PL.html`` beside ``path``."""
    from statrl_drake.drake import record as record_episode
    from statrl_drake.policies import EpsilonGreedyPolicy

    path = pathlib.Path(path)
    features, paths = env().book_features(), []
    for method in config.methods:
        result = trial["decreasing"][method]
        policy = EpsilonGreedyPolicy(features, np.array(result["theta"]), result["epsilon"])
        out = path.with_name(f"{path.stem}_{method}.html")
        record_episode(env(), policy, out, seed=0, horizon=config.record_horizon)
        paths.append(out)
    return paths
