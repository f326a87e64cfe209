"""Figure 4.7: SRPI on the swing-up inverted pendulum (Drake cart-pole), §4.5.1.

The Drake cart-pole (``systems/cartpole.yaml``: 8 kg cart, 2 kg pole of 0.5 m, +-50 N or
coasting, decisions every 0.1 s, uniform start over the book's state box, reward cos of the
next angle), the book's 48 basis functions (16 Gaussian kernels, sigma = pi, over
{0, 2pi/3, 4pi/3, 2pi} x {-3pi, -pi, pi, 3pi}, copied over the 3 actions), N = 10 episodes
of T = 100 steps per round, gamma 0.95, Gibbs improvement with tau = L, 20 runs (the three
learners and the temperature: :mod:`statrl_drake.experiments._ch4`). Performance: the mean
discounted return of 20 fresh test episodes, never used for learning (the same start states
for every policy of a run). The book's reading: SRPI keeps improving over
all rounds while nu = 0 and nu = 1 stop after the middle ones; IWCV's nu rises quickly and
then stays at medium values. Writes Meshcat recordings of run 0's final SRPI and nu = 1
policies (Figures 4.8 and 4.9).
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _ch4, stats

from statrl_drake.value import NU_GRID

NAME = "fig4_7"
REPRODUCES = "Figure 4.7: SRPI vs nu=0 and nu=1 on the Drake swing-up pendulum; chosen nu; Meshcat"

SCENARIOS = {"pendulum": "cartpole", "mountain_car": "mountain_car"}


@dataclass
class Config:
    """Settings of Figures 4.7 and 4.11 (defaults: the book's protocol)."""

    n_trials: int = 20
    """Independent runs (the book: 20)."""
    task: str = "pendulum"
    """``"pendulum"`` (Drake cart-pole, §4.5.1) or ``"mountain_car"`` (§4.5.2)."""
    n_per_round: int = 10
    """Episodes collected per round N."""
    horizon: int = 100
    """Steps per episode T."""
    n_iterations: int = 10
    """Policy-iteration rounds L (not stated in the book; our choice)."""
    gamma: float = 0.95
    """Discount factor."""
    temperature: str = "book"
    """Gibbs temperature: ``"book"`` (tau = L) or ``"inverse"`` (tau = 1 / L)."""
    test_episodes: int = 20
    """Fresh test episodes per evaluated policy (not stated in the book; our choice)."""
    nus: tuple[float, ...] = NU_GRID
    """IWCV's candidates."""
    n_folds: int = 5
    """Folds of IWCV."""
    methods: tuple[str, ...] = _ch4.METHODS
    """Learners: ``nu0``, ``nu1``, ``srpi``."""
    record: bool = True
    """Meshcat recordings of trial 0's final SRPI and nu = 1 policies."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_trials=1,
            n_per_round=3,
            horizon=20,
            n_iterations=2,
            test_episodes=2,
            nus=(0.0, 1.0),
            n_folds=3,
        )


@functools.lru_cache(maxsize=4)
def drake_env(task: str):
    """The Drake env of ``task`` (cached: one diagram per task and process)."""
    from statrl_drake.drake import make_env

    if task not in SCENARIOS:
        raise ValueError(f"task must be one of {tuple(SCENARIOS)}, got {task!r}")
    return make_env(SCENARIOS[task])


def book_features(task: str):
    """The book's Gaussian kernels of ``task`` copied over its 3 actions."""
    from statrl_drake.envs.classic import BookMountainCar, BookPendulum

    return (BookPendulum() if task == "pendulum" else BookMountainCar()).book_features()


def temperature(config: Config):
    if config.temperature == "book":
        return lambda it: float(it)
    if config.temperature == "inverse":
        return lambda it: 1.0 / it
    raise ValueError(f"temperature must be 'book' or 'inverse', got {config.temperature!r}")


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """One trial of the three learners on the Drake task; ``progress`` as in
    :func:`statrl_drake.experiments._ch4.run_learners`."""
    env = drake_env(config.task)
    features = book_features(config.task)
    rng = np.random.default_rng(seed)
    initial_theta = rng.normal(size=features.n_features)
    collect_seed, test_seed = (int(v) for v in rng.integers(2**63, size=2))

    def make_collect():
        collect_rng = np.random.default_rng(collect_seed)
        return lambda policy, it: env.rollout(
            policy, config.n_per_round, config.horizon, collect_rng
        )

    def evaluate(policy):
        # The same test start states for every policy of the trial (paired comparisons).
        test = env.rollout(
            policy, config.test_episodes, config.horizon, np.random.default_rng(test_seed)
        )
        return float(np.mean(test.returns(config.gamma)))

    return _ch4.run_learners(config, features, config.gamma, make_collect, evaluate,
                             temperature(config), initial_theta, seed, progress)  # fmt: skip


def summarize(config: Config, trials: list[dict]) -> dict:
    out = _ch4.summarize_curves(config.methods, trials, config.n_per_round)
    out["task"] = config.task
    out["claims"] = _ch4.curve_claims(config.methods, trials, config.task)
    return out


def record_policies(config: Config, trials: list[dict], out_dir, stem: str) -> list:
    """Meshcat HTML of trial 0's final SRPI and nu = 1 policies (``STEM_srpi.html``, ...)."""
    if not config.record:
        return []
    return record_trial(config, trials[0], pathlib.Path(out_dir) / f"{stem}.html")


def record_trial(config: Config, trial: dict, path) -> list:
    """Meshcat HTML of ``trial``'s final SRPI and nu = 1 policies, beside ``path``:
    ``<stem>_srpi.html`` and ``<stem>_nu1.html`` (``statrl record``)."""
    from statrl_drake.drake import record
    from statrl_drake.policies import GibbsPolicy

    path = pathlib.Path(path)
    env, features, paths = drake_env(config.task), book_features(config.task), []
    for method in ("srpi", "nu1"):
        if method not in config.methods:
            continue
        result = trial[method]
        policy = GibbsPolicy(features, np.array(result["theta"]), tau=result["tau"])
        out = path.with_name(f"{path.stem}_{method}.html")
        record(env, policy, out, seed=0, horizon=config.horizon)
        paths.append(out)
    return paths


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return plot_task(config, trials, summary, out_dir, NAME, "Swing-up pendulum (Drake)")


def plot_task(config, trials, summary, out_dir, name: str, title: str) -> list:
    plt = stats.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10.4, 3.9))
    _ch4.plot_returns(
        axes[0],
        summary,
        summary["methods"],
        "(a) performance",
        f"discounted return (gamma {config.gamma:g}, T = {config.horizon})",
    )
    if "nu_mean" in summary:
        _ch4.plot_nu(axes[1], summary, "(b) nu chosen by IWCV in SRPI")
    fig.suptitle(f"{title}, N = {config.n_per_round} per round, {len(trials)} runs")
    return [stats.save_figure(fig, pathlib.Path(out_dir) / f"{name}.png")]


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record_policies(config, trials, out_dir, NAME)


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final SRPI and nu = 1 policies (``statrl record``)."""
    return record_trial(config, trial, path)
