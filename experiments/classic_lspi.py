"""On-policy LSPI with the book's Gaussian kernels on the three classic control tasks.

The demonstration of the Drake machinery: the swing-up inverted pendulum
(§4.5.1), the mountain car (§4.5.2) and the acrobot (§6.3), each a Drake diagram, learned
by least-squares policy iteration (ch. 2) with Gibbs improvement, the book's kernels and
sample sizes:

============  =====================================  ========  =====  ====  =================
task          kernels (x 3 actions)                  sigma     N x T  gamma  Gibbs temperature
============  =====================================  ========  =====  ====  =================
pendulum      {0, 2pi/3, 4pi/3, 2pi} x {-3pi, -pi,   pi        10x100  0.95  tau = l (§4.5.1)
              pi, 3pi} (16)
mountain car  {-1.2, 0.35, 0.5} x {-1.5, -0.5, 0.5,  1         10x100  0.95  tau = l (§4.5.2)
              1.5} (12)
acrobot       {-pi..pi in 5} x {-pi, 0, pi}^3 (135)  pi        20x150  1     eta = 10 - l + 1
============  =====================================  ========  =====  ====  =================

Each round ``l`` collects ``N`` episodes with the current policy, evaluates it by LSPI on
those episodes alone (on-policy; ch. 4 adds sample reuse) and improves it. The book's
schedule ``tau = l`` for the pendulum and mountain car *raises* the temperature over the
rounds; we follow it as printed (``temperature="book"``). With it the test returns peak
after one or two rounds and then fall back as the policy grows more random;
``temperature="inverse"`` (``tau = 1/l``) keeps the gains (measured over 10 trials: pendulum
-31.3 -> +2.6, mountain car 1.2 -> 22.3, acrobot 9.2 -> 13.7, against -22.6, 0.5 and 11.9
with the book's schedule). Performance is the average undiscounted sum of rewards of
test episodes of the current policy (acrobot: 50 episodes of 300 steps, as in §6.3; the
others: 20 of 100), which are never used for learning.

``backend="drake"`` (default) simulates every task as its Drake diagram; ``backend="book"``
runs the pendulum and mountain car on the book's difference equations instead (batched
numpy; the acrobot has no such equations in the book and always uses Drake).
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib
import warnings
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats

from statrl_drake.features import GaussianKernel, StateActionCopy, gaussian_grid_centers
from statrl_drake.policies import GibbsPolicy
from statrl_drake.value import IllConditionedWarning, policy_iteration

NAME = "classic_lspi"
REPRODUCES = (
    "Drake demo (§4.5.1, §4.5.2, §6.3): on-policy LSPI with Gibbs improvement on the "
    "swing-up pendulum, mountain car and acrobot; learning curves and Meshcat recordings"
)
TASKS = ("pendulum", "mountain_car", "acrobot")
SCENARIOS = {"pendulum": "cartpole", "mountain_car": "mountain_car", "acrobot": "acrobot"}


@dataclass(frozen=True)
class TaskSpec:
    """The book's learning setup for one task."""

    centers: np.ndarray
    sigma: float
    n_episodes: int
    horizon: int
    gamma: float
    test_episodes: int
    test_horizon: int

    def temperature(self, task: str, iteration: int, schedule: str = "book") -> float:
        """Gibbs temperature of round ``iteration`` (1-based)."""
        if schedule == "inverse":
            return 1.0 / iteration
        if schedule != "book":
            raise ValueError(f"schedule must be 'book' or 'inverse', got {schedule!r}")
        if task == "acrobot":
            return float(max(10 - iteration + 1, 1))  # eta = 10 - l + 1 (§6.3)
        return float(iteration)  # tau = l (§4.5.1)


def task_spec(task: str) -> TaskSpec:
    """Kernels and sample sizes of the book for ``task``."""
    pi = np.pi
    if task == "pendulum":
        centers = gaussian_grid_centers(
            [0, 2 * pi / 3, 4 * pi / 3, 2 * pi], [-3 * pi, -pi, pi, 3 * pi]
        )
        return TaskSpec(centers, pi, 10, 100, 0.95, 20, 100)
    if task == "mountain_car":
        centers = gaussian_grid_centers([-1.2, 0.35, 0.5], [-1.5, -0.5, 0.5, 1.5])
        return TaskSpec(centers, 1.0, 10, 100, 0.95, 20, 100)
    if task == "acrobot":
        centers = gaussian_grid_centers(
            np.linspace(-pi, pi, 5), [-pi, 0, pi], [-pi, 0, pi], [-pi, 0, pi]
        )
        return TaskSpec(centers, pi, 20, 150, 1.0, 50, 300)
    raise ValueError(f"unknown task {task!r}; expected one of {TASKS}")


@dataclass
class Config:
    """Settings of the classic-control LSPI demonstration (defaults: the full run)."""

    n_trials: int = 10
    """Independent learning runs per task."""
    tasks: tuple[str, ...] = TASKS
    """Which tasks to learn."""
    n_iterations: int = 10
    """Policy-iteration rounds (the acrobot's eta = 10 - l + 1 reaches 1 at round 10)."""
    backend: str = "drake"
    """``"drake"``: every task as a Drake diagram; ``"book"``: the book's equations for the
    pendulum and mountain car."""
    episode_scale: float = 1.0
    """Multiplies N and the test-episode counts (``--quick`` shrinks them)."""
    horizon_scale: float = 1.0
    """Multiplies T and the test horizon (``--quick`` shrinks them)."""
    temperature: str = "book"
    """Gibbs temperature schedule: ``"book"`` (tau = l; acrobot eta = 10 - l + 1) or
    ``"inverse"`` (tau = 1 / l, greedier each round)."""
    record: bool = True
    """Write a Meshcat HTML recording of trial 0's final policy for each task."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self, n_trials=1, n_iterations=2, episode_scale=0.2, horizon_scale=0.2
        )


@functools.lru_cache(maxsize=8)
def make_env(task: str, backend: str = "drake"):
    """The environment of ``task``: a Drake diagram, or the book's equations.

    Cached: one env per task and process, because pydrake never frees a diagram that holds
    Python systems, so building one per trial would grow a worker's memory."""
    if backend not in ("drake", "book"):
        raise ValueError(f"backend must be 'drake' or 'book', got {backend!r}")
    if backend == "book" and task != "acrobot":
        from statrl_drake.envs.classic import BookMountainCar, BookPendulum

        return BookPendulum() if task == "pendulum" else BookMountainCar()
    from statrl_drake.drake.tasks import make_env as make_drake_env

    return make_drake_env(SCENARIOS[task])


def _scaled(value: int, scale: float) -> int:
    return max(1, int(round(value * scale)))


def features_for(task: str) -> StateActionCopy:
    spec = task_spec(task)
    return StateActionCopy(GaussianKernel(spec.centers, spec.sigma), 3)


def tested_gibbs_iteration(env, features, gamma, collect_batch, tau, n_iterations, test_n,
                           test_horizon, rng, **options) -> tuple:  # fmt: skip
    """Online Gibbs policy iteration, ``n_iterations`` rounds at temperature ``tau(round)``,
    on the batches ``collect_batch(policy, round)``; each policy is first scored on
    ``test_n`` fresh episodes of ``test_horizon`` steps (their mean sum of rewards), and so
    is the learned one. ``options`` go to :func:`~statrl_drake.value.policy_iteration`.
    Returns ``(result, test_returns)``. Small batches give ill-conditioned designs, which
    the guarded solver regularises: their warnings are silenced."""
    test_returns: list[float] = []

    def collect(policy, iteration):
        test = env.rollout(policy, test_n, test_horizon, rng)
        test_returns.append(float(np.mean(test.rewards.sum(axis=1))))
        return collect_batch(policy, iteration)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        result = policy_iteration(features, gamma, collect=collect, rule="gibbs", tau=tau,
                                  max_iterations=n_iterations, tol=0.0, **options)  # fmt: skip
    test = env.rollout(result.policy, test_n, test_horizon, rng)
    test_returns.append(float(np.mean(test.rewards.sum(axis=1))))
    return result, test_returns


def learn(task: str, config: Config, rng: np.random.Generator, env=None, tick=None) -> dict:
    """One LSPI run on ``task``: the learning curve and the final parameters; ``tick()``
    (optional) after each policy-iteration round's collection."""
    spec = task_spec(task)
    env = env if env is not None else make_env(task, config.backend)
    features = features_for(task)
    n, horizon = (
        _scaled(spec.n_episodes, config.episode_scale),
        _scaled(spec.horizon, config.horizon_scale),
    )
    test_n = _scaled(spec.test_episodes, config.episode_scale)
    test_horizon = _scaled(spec.test_horizon, config.horizon_scale)

    def collect_batch(policy, iteration):
        batch = env.rollout(policy, n, horizon, rng)
        if tick is not None:
            tick()
        return batch

    result, test_returns = tested_gibbs_iteration(
        env, features, spec.gamma, collect_batch,
        lambda it: spec.temperature(task, it, config.temperature), config.n_iterations,
        test_n, test_horizon, rng,
    )  # fmt: skip
    final = result.policy
    return {
        "test_return": test_returns,
        "train_return": result.returns,
        "theta": result.theta.tolist(),
        "tau": final.tau,
    }


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """LSPI on every task from one random stream; ``progress(done, total)`` counts the
    rounds, ``n_iterations + 1`` per task (its collections, then its final test)."""
    rng = np.random.default_rng(seed)
    per_task = config.n_iterations + 1
    total, done = per_task * len(config.tasks), 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total)

    out = {}
    for k, task in enumerate(config.tasks):
        out[task] = learn(task, config, rng, tick=tick)
        done = (k + 1) * per_task - 1  # a run that converged early skips its other rounds
        tick()
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    """``return_first``/``return_last``: mean test sum of rewards before and after learning."""
    out: dict = {"return_first": {}, "return_last": {}, "curve_mean": {}, "curve_std": {}}
    for task in config.tasks:
        curves = np.array([t[task]["test_return"] for t in trials])
        out["return_first"][task] = float(curves[:, 0].mean())
        out["return_last"][task] = float(curves[:, -1].mean())
        out["curve_mean"][task] = curves.mean(axis=0).tolist()
        out["curve_std"][task] = curves.std(axis=0).tolist()
    out["tasks"] = list(config.tasks)
    out["backend"] = config.backend
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    tasks = summary["tasks"]
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.3 * len(tasks), 3.6), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        mean = np.array(summary["curve_mean"][task])
        std = np.array(summary["curve_std"][task])
        rounds = np.arange(1, mean.size + 1)
        ax.plot(rounds, mean, marker="o")
        ax.fill_between(rounds, mean - std, mean + std, alpha=0.25)
        ax.set_title(task)
        ax.set_xlabel("policy-iteration round (last: final policy)")
        ax.set_ylabel("test sum of rewards")
        ax.grid(alpha=0.3)
    fig.suptitle(f"On-policy LSPI, Gibbs improvement, {len(trials)} trials ({config.backend})")
    path = pathlib.Path(out_dir) / "classic_lspi.png"
    stats.save_figure(fig, path)
    return [path]


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """Meshcat HTML recordings of trial 0's final (Gibbs) policy, one per task."""
    if not config.record:
        return []
    return [_record_task(task, trials[0], pathlib.Path(out_dir) / f"{task}.html")
            for task in config.tasks]  # fmt: skip


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final (Gibbs) policy: at ``path`` for one task, at
    ``<stem>-<task>.html`` beside it for several (``statrl record``)."""
    path = pathlib.Path(path)
    if len(config.tasks) == 1:
        return [_record_task(config.tasks[0], trial, path)]
    return [_record_task(task, trial, path.with_name(f"{path.stem}-{task}{path.suffix}"))
            for task in config.tasks]  # fmt: skip


def _record_task(task: str, trial: dict, path: pathlib.Path) -> pathlib.Path:
    from statrl_drake.drake.meshcat import record

    policy = GibbsPolicy(features_for(task), np.array(trial[task]["theta"]), tau=trial[task]["tau"])
    record(make_env(task, "drake"), policy, path, seed=0)
    return path
