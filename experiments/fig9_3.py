"""Figure 9.3: PGPE-OB's hyper-parameter trajectories on the expected-return surface.

Book §9.2.4.3 on the 1-D task of §9.2.4.1 with ``N = 10`` and ``T = 10``: PGPE with the
optimal baseline (:func:`~statrl_drake.search.pgpe.pgpe`, ``baseline="optimal"``) runs 50
updates from the initial prior means ``eta_0`` in {-1.6, -0.8, -0.1} with the initial
deviation ``tau_0 = 1``. The background is the contour of the expected return
``J(eta, tau) = E_{theta ~ N(eta, tau^2)} J(theta)``, computed exactly here
(:meth:`~statrl_drake.envs.toy.LinearToyTask.expected_return_prior`) rather than estimated.
The book's reading: the maximum lies at the middle bottom (``tau -> 0``, ``eta`` at the
best linear gain), and PGPE-OB leads every start there quickly.

The step is the normalised one of :func:`~statrl_drake.search.common.ascent_step` (the book
gives no step size); a deviation driven negative is set to 0.05 (§9.2.4.3). Each trial runs
the three starts; the figure draws trial 0 as the book draws one run per start, and the
others faintly.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np

from statrl_drake.envs.toy import LinearStateFeatures, LinearToyTask
from statrl_drake.policies import DeterministicLinearPolicy, GaussianPrior
from statrl_drake.search.pgpe import pgpe

NAME = "fig9_3"
REPRODUCES = "Figure 9.3: PGPE-OB trajectories of (eta, tau) on the expected-return contour"


@dataclass
class Config:
    """Settings of Figure 9.3 (defaults: the book's protocol)."""

    n_trials: int = 5
    """Independent runs of the three starts (the book draws one)."""
    initial_means: tuple[float, ...] = (-1.6, -0.8, -0.1)
    """eta_0 of the three trajectories."""
    initial_deviation: float = 1.0
    """tau_0."""
    n_iterations: int = 50
    n_episodes: int = 10
    horizon: int = 10
    learning_rate: float = 0.1
    """Length of each normalised step (the book gives none)."""
    gamma: float = 0.9
    grid_eta: tuple[float, float, int] = (-2.0, 0.4, 97)
    """Contour grid over eta: (low, high, points)."""
    grid_tau: tuple[float, float, int] = (0.0, 1.2, 61)
    """Contour grid over tau: (low, high, points); tau = 0 is the deterministic policy."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self, n_trials=1, n_iterations=10, grid_eta=(-2.0, 0.4, 13), grid_tau=(0.0, 1.2, 7)
        )


def _env(config: Config) -> LinearToyTask:
    return LinearToyTask(gamma=config.gamma)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """The three PGPE-OB trajectories of one trial and their exact returns."""
    env = _env(config)
    policy = DeterministicLinearPolicy(LinearStateFeatures())
    seeds = np.random.SeedSequence(seed).spawn(len(config.initial_means))
    out = {}
    for eta0, child in zip(config.initial_means, seeds, strict=True):
        result = pgpe(
            env,
            policy,
            GaussianPrior([eta0], config.initial_deviation),
            n_iterations=config.n_iterations,
            n_episodes=config.n_episodes,
            horizon=config.horizon,
            gamma=config.gamma,
            learning_rate=config.learning_rate,
            baseline="optimal",
            rng=np.random.default_rng(child),
        )
        eta, tau = result.params[:, 0], result.params[:, 1]
        out[str(eta0)] = {
            "eta": eta,
            "tau": tau,
            "expected_return": env.expected_return_prior(eta, tau, config.horizon),
            "resets": int(result.resets.sum()),
        }
    return out


def _surface(config: Config) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    env = _env(config)
    eta = np.linspace(*config.grid_eta[:2], int(config.grid_eta[2]))
    tau = np.linspace(*config.grid_tau[:2], int(config.grid_tau[2]))
    e, t = np.meshgrid(eta, tau)
    # tau = 0 is the deterministic policy; the quadrature handles it (theta = eta exactly).
    return eta, tau, env.expected_return_prior(e, t, config.horizon, n_nodes=1001)


def summarize(config: Config, trials: list[dict]) -> dict:
    """Where each start ends (mean over trials) against the surface's maximum."""
    env = _env(config)
    theta_star, j_star = env.optimal_linear_gain(config.horizon)
    starts = {}
    for key in map(str, config.initial_means):
        final_eta = np.array([t[key]["eta"][-1] for t in trials])
        final_tau = np.array([t[key]["tau"][-1] for t in trials])
        returns = np.array([t[key]["expected_return"] for t in trials])  # (trials, K + 1)
        within = np.argmax(returns >= 0.99 * j_star, axis=1).astype(float)
        within[~np.any(returns >= 0.99 * j_star, axis=1)] = np.nan
        starts[key] = {
            "final_eta_mean": float(final_eta.mean()),
            "final_tau_mean": float(final_tau.mean()),
            "initial_return": float(returns[0, 0]),
            "final_return_mean": float(returns[:, -1].mean()),
            "final_return_fraction_of_optimum": float(returns[:, -1].mean() / j_star),
            "iterations_to_99pct_of_optimum": [None if np.isnan(v) else int(v) for v in within],
        }
    return {
        "optimum": {"eta": theta_star, "tau": 0.0, "expected_return": j_star},
        "starts": starts,
    }


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """The contour of J(eta, tau) with the PGPE-OB trajectories (trial 0 bold)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    eta, tau, surface = _surface(config)
    fig = Figure(figsize=(7.5, 5.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    filled = ax.contourf(eta, tau, surface, levels=25, cmap="viridis")
    ax.contour(eta, tau, surface, levels=25, colors="k", linewidths=0.3, alpha=0.5)
    fig.colorbar(filled, ax=ax, label="expected return J(eta, tau)")
    colors = ("tab:red", "tab:orange", "white", "tab:pink", "tab:cyan")
    for k, key in enumerate(map(str, config.initial_means)):
        color = colors[k % len(colors)]
        for i, trial in enumerate(trials):
            bold = i == 0
            ax.plot(trial[key]["eta"], trial[key]["tau"], "-o" if bold else "-", color=color,
                    ms=2.5, lw=1.4 if bold else 0.6, alpha=1.0 if bold else 0.5,
                    label=f"eta_0 = {key}" if bold else None)  # fmt: skip
        ax.plot(trials[0][key]["eta"][0], trials[0][key]["tau"][0], "s", color=color, ms=7)
    opt = summary["optimum"]
    ax.plot(opt["eta"], 0.0, "*", color="yellow", ms=16, mec="k", label="maximum")
    ax.set_xlim(config.grid_eta[0], config.grid_eta[1])
    ax.set_ylim(config.grid_tau[0], config.grid_tau[1])
    ax.set_xlabel("prior mean eta")
    ax.set_ylabel("prior deviation tau")
    ax.set_title(
        f"Figure 9.3: PGPE-OB, N = {config.n_episodes}, T = {config.horizon}, "
        f"{config.n_iterations} iterations"
    )
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    path = pathlib.Path(out_dir) / "fig9_3.png"
    fig.savefig(path, dpi=120)
    return [path]
