"""Chapter 2: LSPI with Gaussian kernels on the two chain walks and the maze.

Book ch. 2 has no numbered experiment; this one exercises every part of §2.2 on the
book's own tabular tasks, where the exact answers are known:

- data: ``N`` episodes of ``T`` steps from the uniformly random policy (offline LSPI: the
  same samples evaluate every policy, as in Lagoudakis & Parr 2003), for a grid of ``N``;
- features: Gaussian kernels copied over the actions (eq. 3.1) — the chain of §4.2.4 with
  centres {1, 5, 10}, sigma 10; the chain of §5.1.5 with centres {1, 3, 5, 7, 9} plus a
  constant, sigma 1.5; the maze with centres on the 3 x 3 grid {1, 3, 5}^2 of cell
  coordinates plus a constant, sigma 1.5 (our choice; the book's maze has no kernels);
- methods: the Bellman-residual estimator (eq. 2.2, ``br``) and the fixed-point one
  (LSTD-Q, ``fp``), each with no regularisation at the book's kernel width, and with ridge
  or LASSO where 5-fold CV (§2.2.4) picks both ``lam`` and the kernel width; CV is run
  once per data set, on the evaluation of the behaviour policy the data came from (the one
  policy whose Q the data estimate without bias), and the choice is kept for all rounds
  (re-selecting every round, ``policy_iteration(cv=...)``, costs up to ``max_iterations``
  times as much);
- improvement: greedy, at most ``max_iterations`` rounds;
- measured: whether the final greedy policy is optimal in every state (ties allowed), and
  the mean squared error over all ``(s, a)`` of the final Q estimate against the exact
  ``Q^pi`` of the policy it evaluated.
"""

from __future__ import annotations

import dataclasses
import pathlib
import warnings
from dataclasses import dataclass, field

import numpy as np
from statrl_drake.experiments import stats

from statrl_drake.envs import book_maze, chain_walk_ch4, chain_walk_ch5
from statrl_drake.envs.tabular import TabularMDP
from statrl_drake.features import ConstantFeature, FeatureConcat, GaussianKernel, StateActionCopy
from statrl_drake.policies import UniformPolicy
from statrl_drake.value import IllConditionedWarning, cross_validate, policy_iteration

NAME = "ch2_lspi"
REPRODUCES = (
    "Ch. 2 (§2.2): LSPI on the chain walks and the maze — Bellman-residual vs fixed-point, "
    "no/ridge/LASSO regularisation with CV; optimal-policy rate and Q MSE vs episodes"
)

METHODS = {
    # name: (estimator, regulariser, cross-validated)
    "br": ("bellman_residual", "none", False),
    "br_ridge_cv": ("bellman_residual", "ridge", True),
    "br_lasso_cv": ("bellman_residual", "lasso", True),
    "fp": ("fixed_point", "none", False),
    "fp_ridge_cv": ("fixed_point", "ridge", True),
    "fp_lasso_cv": ("fixed_point", "lasso", True),
}
TASKS = ("chain_ch4", "chain_ch5", "maze")


@dataclass
class Config:
    """Settings of the chapter-2 experiment (defaults: the full run)."""

    n_trials: int = 20
    """Independent repetitions (each draws its own data sets)."""
    tasks: tuple[str, ...] = TASKS
    """Which of the book's tabular tasks to run."""
    n_episodes: tuple[int, ...] = (2, 5, 10, 20, 50)
    """Numbers of training episodes N (the x-axis)."""
    horizon: dict[str, int] = field(
        default_factory=lambda: {"chain_ch4": 10, "chain_ch5": 10, "maze": 20}
    )
    """Episode length T per task (the chain experiments of ch. 4-5 use T = 10)."""
    methods: tuple[str, ...] = tuple(METHODS)
    """Estimator / regulariser combinations (see METHODS)."""
    lams: tuple[float, ...] = (1e-4, 1e-3, 1e-2, 1e-1)
    """Candidate regularisation strengths for CV."""
    width_factors: tuple[float, ...] = (0.5, 1.0, 2.0)
    """Candidate kernel widths for CV, as multiples of the task's default width."""
    n_folds: int = 5
    """K of the K-fold cross-validation (§2.2.4)."""
    max_iterations: int = 10
    """Cap on policy-iteration rounds."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_trials=2,
            n_episodes=(5, 20),
            max_iterations=4,
            lams=(0.0, 1e-2),
            width_factors=(1.0, 2.0),
            n_folds=3,
        )


def _task(name: str) -> tuple[TabularMDP, np.ndarray, float, bool, object]:
    """The MDP, kernel centres, default width, constant feature flag, and kernel transform."""
    if name == "chain_ch4":
        return chain_walk_ch4(), np.array([1.0, 5.0, 10.0]), 10.0, False, None
    if name == "chain_ch5":
        return chain_walk_ch5(), np.array([1.0, 3.0, 5.0, 7.0, 9.0]), 1.5, True, None
    if name == "maze":
        mdp = book_maze()
        grid = np.array([[x, y] for x in (1.0, 3.0, 5.0) for y in (1.0, 3.0, 5.0)])
        return mdp, grid, 1.5, True, mdp.coordinates_of
    raise ValueError(f"unknown task {name!r}; expected one of {TASKS}")


def _feature_factory(centers, with_constant, transform, n_actions):
    def build(sigma: float) -> StateActionCopy:
        kernel = GaussianKernel(centers, sigma, transform=transform)
        state = FeatureConcat([kernel, ConstantFeature()]) if with_constant else kernel
        return StateActionCopy(state, n_actions)

    return build


def _evaluate(mdp: TabularMDP, result, optimal_mask: np.ndarray) -> dict:
    labels = mdp.state_labels[:, None]
    greedy = result.policy.greedy_actions(labels)
    good = optimal_mask[np.arange(mdp.n_states), greedy]
    _, q_true = mdp.policy_evaluation(result.evaluated[-1])
    # The last fit estimated Q of evaluated[-1], in the features the policy was improved with.
    q_est = result.policy.features.q_values(labels, result.theta)
    return {
        "optimal": bool(np.all(good)),
        "optimal_state_fraction": float(np.mean(good)),
        "q_mse": float(np.mean((q_est - q_true) ** 2)),
        "n_iterations": result.n_iterations,
        "converged": result.converged,
        "selected": [list(map(float, s)) for s in result.selected],
    }


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """One repetition: for every task and N, draw data and run every method on it."""
    rng = np.random.default_rng(seed)
    out: dict = {}
    for task in config.tasks:
        mdp, centers, sigma, with_constant, transform = _task(task)
        factory = _feature_factory(centers, with_constant, transform, mdp.n_actions)
        mask = mdp.optimal_action_mask()
        out[task] = {m: {} for m in config.methods}
        for n in config.n_episodes:
            behaviour = UniformPolicy(mdp.n_actions)
            data = mdp.rollout(behaviour, n, config.horizon[task], rng)
            cv_seed = int(rng.integers(2**31))
            for method in config.methods:
                estimator, regularizer, with_cv = METHODS[method]
                with warnings.catch_warnings():
                    # Few episodes leave (s, a) pairs unvisited: the guarded solver regularises.
                    warnings.simplefilter("ignore", IllConditionedWarning)
                    width, lam = sigma, 0.0
                    if with_cv:
                        choice = cross_validate(
                            data,
                            factory,
                            behaviour,
                            mdp.gamma,
                            sigmas=[sigma * f for f in config.width_factors],
                            lams=config.lams,
                            estimator=estimator,
                            regularizer=regularizer,
                            n_folds=config.n_folds,
                            rng=np.random.default_rng(cv_seed),
                        )
                        width, lam = choice.best_sigma, choice.best_lam
                    result = policy_iteration(
                        factory(width),
                        mdp.gamma,
                        episodes=data,
                        rule="greedy",
                        estimator=estimator,
                        regularizer=regularizer,
                        lam=lam,
                        max_iterations=config.max_iterations,
                    )
                result.selected.append((width, lam))
                out[task][method][str(n)] = _evaluate(mdp, result, mask)
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    """Rates and MSEs per method and task, one entry per N (in ``n_episodes`` order)."""
    rate: dict = {m: {} for m in config.methods}
    mse: dict = {m: {} for m in config.methods}
    mse_median: dict = {m: {} for m in config.methods}
    state_fraction: dict = {m: {} for m in config.methods}
    for method in config.methods:
        for task in config.tasks:
            cells = [[t[task][method][str(n)] for t in trials] for n in config.n_episodes]
            rate[method][task] = [float(np.mean([c["optimal"] for c in cell])) for cell in cells]
            state_fraction[method][task] = [
                float(np.mean([c["optimal_state_fraction"] for c in cell])) for cell in cells
            ]
            mse[method][task] = [float(np.mean([c["q_mse"] for c in cell])) for cell in cells]
            mse_median[method][task] = [
                float(np.median([c["q_mse"] for c in cell])) for cell in cells
            ]
    return {
        "n_episodes": list(config.n_episodes),
        "tasks": list(config.tasks),
        "methods": list(config.methods),
        "optimal_policy_rate": rate,
        "q_mse": mse,
        "q_mse_median": mse_median,
        "optimal_state_fraction": state_fraction,
    }


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    tasks = summary["tasks"]
    rows = (
        ("optimal_policy_rate", "optimal in every state", False),
        ("optimal_state_fraction", "fraction of states optimal", False),
        ("q_mse_median", "median Q MSE", True),
    )
    fig, axes = plt.subplots(3, len(tasks), figsize=(4.2 * len(tasks), 9.5), squeeze=False)
    n = summary["n_episodes"]
    for col, task in enumerate(tasks):
        for method in summary["methods"]:
            style = "-" if method.startswith("br") else "--"
            for row, (key, _, _) in enumerate(rows):
                axes[row, col].plot(n, summary[key][method][task], style, marker="o", label=method)
        axes[0, col].set_title(task)
        for row, (_, label, log_y) in enumerate(rows):
            ax = axes[row, col]
            ax.set_xscale("log")
            ax.set_xticks(n, [str(v) for v in n])
            ax.minorticks_off()
            ax.set_xlabel("training episodes N")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if log_y:
                ax.set_yscale("log")
            else:
                ax.set_ylim(-0.05, 1.05)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(
        f"LSPI (ch. 2) over {len(trials)} trials; solid: Bellman residual, dashed: fixed point"
    )
    path = pathlib.Path(out_dir) / "ch2_lspi.png"
    stats.save_figure(fig, path)
    return [path]
