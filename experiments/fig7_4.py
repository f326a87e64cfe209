"""Figure 7.4: ordinary vs natural policy gradients on the 1-D linear-quadratic task (§7.3.2).

The task (:func:`statrl_drake.envs.lq.natural_gradient_lq`): ``s' = s + a``,
``r = -(0.5 s^2 + 0.05 a^2)``, ``gamma = 0.95``, Gaussian policy ``a ~ N(mu s, sigma^2)``
(eq. 7.1 with ``phi(s) = s``), optimum ``(mu*, sigma*) = (-0.912, 0)``. Settings the book
leaves open and our choices: horizon ``T = 20``; start state ``s_1 ~ N(0, 0.1^2)`` (see
``natural_gradient_lq``; the summary also reports what ``N(0, 1)`` changes).

What is computed:

- the field (both panels): the exact expected return ``J(mu, sigma)`` as contours and the
  exact directions of the ordinary gradient ``grad J`` and the natural gradient
  ``F^-1 grad J`` (``F`` the exact Fisher information of the trajectory distribution),
  drawn as unit-length arrows, as in the book's figure;
- exact gradient ascent from each start point, with the book's update ``theta <- theta +
  eps d`` (§7.2.1, §7.3.1; ``d`` = ordinary or natural gradient) and the §9.2.4.3 rule that
  resets a negative ``sigma`` to 0.05. The learning rate of each method is its own
  (``lr_ordinary``, ``lr_natural``): the two directions differ in scale by orders of
  magnitude, so no single ``eps`` is fair; ours are near the largest that converge;
- per trial, the same ascent with sampled gradients: REINFORCE with the optimal baseline
  (§7.2.2) and its natural version with the book's Fisher estimator (§7.3.1), ``N``
  episodes per iteration, from the first start point.

"Reaching the optimum" means ``|mu - mu*| <= tol_mu`` and ``sigma <= tol_sigma``: for an
exact ascent the first step there (it then stops), for a sampled one the first step after
which it stays there until the last iteration.
summary.json: the optimum, and for each method the exact-ascent steps to reach it and where
it ended, plus over the trials the fraction that reached it, the median steps, and the final
parameters and expected return.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass, field

import numpy as np
from statrl_drake.experiments import stats

from statrl_drake.envs.lq import LinearStateFeatures, natural_gradient_lq
from statrl_drake.policies import GaussianLinearPolicy
from statrl_drake.search import reinforce
from statrl_drake.search.common import DEVIATION_RESET

NAME = "fig7_4"
REPRODUCES = (
    "Figure 7.4: ordinary vs natural gradient field on the (mu, sigma) plane of the 1-D LQ "
    "task (§7.3.2), with gradient-ascent trajectories of each"
)
METHODS = ("ordinary", "natural")


@dataclass
class Config:
    """Settings of Figure 7.4 (defaults: the full run)."""

    n_trials: int = 10
    """Independent runs of the sampled-gradient ascent."""
    horizon: int = 20
    """Episode length T (not given in §7.3.2)."""
    initial_std: float = 0.1
    """Start state s_1 ~ N(0, initial_std^2) (not given in §7.3.2; see the module docstring)."""
    starts: list = field(default_factory=lambda: [[-0.2, 0.9], [-1.6, 0.9]])
    """Initial (mu, sigma) of the ascents; the sampled runs start from the first."""
    lr_ordinary: float = 0.02
    """eps of the ordinary update theta <- theta + eps grad J."""
    lr_natural: float = 1.0
    """eps of the natural update theta <- theta + eps F^-1 grad J."""
    exact_steps: int = 3000
    """Cap on the exact-gradient ascent steps."""
    n_iterations: int = 300
    """Updates of the sampled-gradient ascent."""
    n_episodes: int = 100
    """Episodes per update of the sampled ascent."""
    tol_mu: float = 0.05
    """|mu - mu*| at most this counts as reaching the optimum ..."""
    tol_sigma: float = 0.1
    """... together with sigma at most this."""
    mu_range: list = field(default_factory=lambda: [-1.8, 0.0])
    """Plotted mu interval."""
    sigma_range: list = field(default_factory=lambda: [0.02, 1.0])
    """Plotted sigma interval (sigma = 0 is the boundary of the policy family)."""
    grid: list = field(default_factory=lambda: [121, 99])
    """Contour grid points along (mu, sigma)."""
    arrows: list = field(default_factory=lambda: [13, 10])
    """Arrow grid points along (mu, sigma)."""
    compare_initial_std: float = 1.0
    """A second start-state spread whose exact-ascent steps the summary also reports."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_trials=2,
            exact_steps=300,
            n_iterations=20,
            n_episodes=20,
            grid=[31, 25],
            arrows=[7, 6],
        )


def _task(config: Config, initial_std: float | None = None):
    s0 = config.initial_std if initial_std is None else initial_std
    return natural_gradient_lq(initial_std=s0)


def _inside(path: np.ndarray, mu_star: float, config: Config) -> np.ndarray:
    return (np.abs(path[:, 0] - mu_star) <= config.tol_mu) & (path[:, 1] <= config.tol_sigma)


def _reached(path: np.ndarray, mu_star: float, config: Config) -> int | None:
    """First step of an exact ascent within the tolerance of the optimum (it stops there)."""
    hit = np.flatnonzero(_inside(path, mu_star, config))
    return int(hit[0]) if hit.size else None


def _settled(path: np.ndarray, mu_star: float, config: Config) -> int | None:
    """First step of a sampled ascent after which it stays within the tolerance.

    Noisy runs can cross the target region on the way (the first ordinary steps are long);
    only staying counts. ``None`` if the last point is outside.
    """
    inside = _inside(path, mu_star, config)
    if not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return int(outside[-1] + 1) if outside.size else 0


def exact_ascent(config: Config, method: str, start, initial_std: float | None = None):
    """Gradient ascent with the exact (natural) gradient; stops on reaching the optimum.

    Returns the path ``(K + 1, 2)``; it ends early if the parameters turn non-finite or
    ``|1 + mu| > 2`` (far outside the plot, where the closed loop is violently unstable).
    """
    task = _task(config, initial_std)
    mu_star = task.riccati_gain()
    lr = config.lr_ordinary if method == "ordinary" else config.lr_natural
    theta = np.array(start, dtype=float)
    path = [theta.copy()]
    for _ in range(config.exact_steps):
        if method == "ordinary":
            d = task.expected_return_gradient(theta[0], theta[1], config.horizon)
        else:
            d = task.natural_gradient(theta[0], theta[1], config.horizon)
        theta = theta + lr * d
        if theta[1] <= 0:
            theta[1] = DEVIATION_RESET
        if not np.all(np.isfinite(theta)) or abs(1 + theta[0]) > 2.0:
            break
        path.append(theta.copy())
        if abs(theta[0] - mu_star) <= config.tol_mu and theta[1] <= config.tol_sigma:
            break
    return np.array(path)


def _sampled_run(config: Config, method: str, rng: np.random.Generator) -> dict:
    task = _task(config)
    mu, sigma = config.starts[0]
    policy = GaussianLinearPolicy(LinearStateFeatures(), mu=np.array([[mu]]), sigma=sigma)
    path = [[mu, sigma]]

    def record(step):
        params = step.current.params
        path.append([float(v) for v in params])
        return abs(1.0 + params[0]) > 2.0  # left the stable region: stop

    diverged = False
    try:
        reinforce(
            task,
            policy,
            n_iterations=config.n_iterations,
            n_episodes=config.n_episodes,
            horizon=config.horizon,
            gamma=task.gamma,
            learning_rate=config.lr_ordinary if method == "ordinary" else config.lr_natural,
            rng=rng,
            baseline="optimal",
            natural=method == "natural",
            step="plain",
            callback=record,
        )
    except (ValueError, FloatingPointError):
        diverged = True  # a step produced non-finite parameters or states
    path_arr = np.array(path)
    diverged = diverged or abs(1.0 + path_arr[-1, 0]) > 2.0
    final = path_arr[-1]
    return {
        "path": path_arr.tolist(),
        "steps_to_optimum": _settled(path_arr, task.riccati_gain(), config),
        "final_params": final.tolist(),
        "final_return": float(task.expected_return(final[0], final[1], config.horizon)),
        "diverged": bool(diverged),
    }


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Both methods' sampled-gradient ascents, with independent random streams."""
    streams = np.random.SeedSequence(seed).spawn(len(METHODS))
    return {
        method: _sampled_run(config, method, np.random.default_rng(stream))
        for method, stream in zip(METHODS, streams, strict=True)
    }


def _exact_summary(config: Config, initial_std: float | None = None) -> dict:
    task = _task(config, initial_std)
    mu_star = task.riccati_gain()
    out = {}
    for method in METHODS:
        runs = []
        for start in config.starts:
            path = exact_ascent(config, method, start, initial_std)
            runs.append(
                {
                    "start": list(start),
                    "steps_to_optimum": _reached(path, mu_star, config),
                    "final_params": path[-1].tolist(),
                    "final_return": float(task.expected_return(*path[-1], config.horizon)),
                }
            )
        out[method] = runs
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    task = _task(config)
    mu_star = task.riccati_gain()
    sampled = {}
    for method in METHODS:
        runs = [t[method] for t in trials]
        steps = [r["steps_to_optimum"] for r in runs if r["steps_to_optimum"] is not None]
        finals = np.array([r["final_params"] for r in runs])
        sampled[method] = {
            "fraction_reached": len(steps) / len(runs),
            "median_steps_to_optimum": float(np.median(steps)) if steps else None,
            "final_params_mean": finals.mean(axis=0).tolist(),
            "final_params_std": finals.std(axis=0).tolist(),
            "final_return_mean": float(np.mean([r["final_return"] for r in runs])),
            "fraction_diverged": float(np.mean([r["diverged"] for r in runs])),
        }
    return {
        "optimum": {
            "mu": mu_star,
            "sigma": 0.0,
            "expected_return": float(task.expected_return(mu_star, 0.0, config.horizon)),
        },
        "tolerance": {"mu": config.tol_mu, "sigma": config.tol_sigma},
        "exact_ascent": _exact_summary(config),
        "sampled_ascent": sampled,
        "exact_ascent_other_start_state": {
            "initial_std": config.compare_initial_std,
            **_exact_summary(config, config.compare_initial_std),
        },
    }


def _field(config: Config):
    task = _task(config)
    mu = np.linspace(*config.mu_range, config.grid[0])
    sigma = np.linspace(*config.sigma_range, config.grid[1])
    mm, ss = np.meshgrid(mu, sigma)
    j = task.expected_return(mm, ss, config.horizon)
    am, asg = np.meshgrid(
        np.linspace(*config.mu_range, config.arrows[0])[1:-1],
        np.linspace(*config.sigma_range, config.arrows[1])[1:-1],
    )
    directions = {
        "ordinary": task.expected_return_gradient(am, asg, config.horizon),
        "natural": task.natural_gradient(am, asg, config.horizon),
    }
    return mm, ss, j, am, asg, directions


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    task = _task(config)
    mm, ss, j, am, asg, directions = _field(config)
    mu_star = summary["optimum"]["mu"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    # -J spans several decades: contour it on a log scale.
    levels = np.geomspace(max(-j.max(), 1e-3), -j.min(), 14)
    for col, method in enumerate(METHODS):
        ax = axes[0, col]
        ax.contour(mm, ss, -j, levels=levels, colors="0.6", linewidths=0.8)
        d = directions[method]
        length = np.hypot(d[0], d[1])
        length[length == 0] = 1.0
        ax.quiver(am, asg, d[0] / length, d[1] / length, angles="xy", color="C0", width=0.004)
        for start in config.starts:
            path = exact_ascent(config, method, start)
            ax.plot(path[:, 0], path[:, 1], "-", color="C3", lw=1.8)
            ax.plot(*path[0], "o", color="C3")
        for t in trials:
            path = np.array(t[method]["path"])
            ax.plot(path[:, 0], path[:, 1], "-", color="C2", lw=0.6, alpha=0.6)
        ax.plot(mu_star, 0.0, "*", color="k", ms=14, clip_on=False, zorder=5)
        ax.set_xlim(*config.mu_range)
        ax.set_ylim(0.0, config.sigma_range[1])
        ax.set_xlabel("mu")
        ax.set_ylabel("sigma")
        ax.set_title(f"({'ab'[col]}) {method} gradient")
    axes[0, 0].plot([], [], "-", color="C3", label="exact-gradient ascent")
    axes[0, 0].plot([], [], "-", color="C2", label="sampled (REINFORCE-OB), per trial")
    axes[0, 0].legend(loc="upper center", fontsize=8)

    ax = axes[1, 0]
    j_star = summary["optimum"]["expected_return"]
    for method, color in zip(METHODS, ("C0", "C1"), strict=True):
        gaps = []
        for t in trials:
            path = np.array(t[method]["path"])
            gap = task.expected_return(path[:, 0], path[:, 1], config.horizon) - j_star
            padded = np.full(config.n_iterations + 1, gap[-1])
            padded[: gap.size] = gap
            gaps.append(-padded)
        gaps = np.array(gaps)
        it = np.arange(gaps.shape[1])
        mean, se = stats.mean_se(gaps)
        ax.plot(it, mean, color=color, label=f"{method} (sampled, mean of {len(gaps)})")
        ax.fill_between(it, np.maximum(mean - se, 1e-8), mean + se, color=color, alpha=0.2)
        exact = exact_ascent(config, method, config.starts[0])
        exact_gap = j_star - task.expected_return(exact[:, 0], exact[:, 1], config.horizon)
        ax.plot(np.arange(exact_gap.size), exact_gap, "--", color=color, label=f"{method} (exact)")
    ax.set_yscale("log")
    ax.set_xlim(0, config.n_iterations)
    ax.set_xlabel("iteration")
    ax.set_ylabel("J* - J(mu, sigma)")
    ax.set_title(f"(c) suboptimality from start {tuple(config.starts[0])}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)

    ax = axes[1, 1]
    for method, color in zip(METHODS, ("C0", "C1"), strict=True):
        for k, t in enumerate(trials):
            path = np.array(t[method]["path"])
            ax.plot(path[:, 0], color=color, lw=0.7, alpha=0.6, label=method if k == 0 else None)
    ax.axhline(mu_star, color="k", ls=":", label="mu*")
    ax.set_xlabel("iteration")
    ax.set_ylabel("mu (sampled runs)")
    ax.set_title("(d) mu of the sampled runs")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)

    fig.suptitle(
        f"Figure 7.4: T = {config.horizon}, s_1 ~ N(0, {config.initial_std}^2), "
        f"eps = {config.lr_ordinary} (ordinary) / {config.lr_natural} (natural)"
    )
    return [stats.save_figure(fig, pathlib.Path(out_dir) / "fig7_4.png")]
