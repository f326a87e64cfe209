"""The losses of §6.4 side by side on one noisy data set: what each fit estimates.

A one-step task with a continuous state makes every fitted Q-function a curve one can look
at: ``s ~ U[0, 1]``, one action, reward ``r = sin(2 pi s) + 0.3 * N(0, 1)``, and with
probability 0.1 Laplacian noise of standard deviation ``outlier_std`` on top (the book's
outlier model of §6.3, here with positive skew: outliers are ``|Laplace|`` so they pull one
way). With ``gamma = 0`` the Bellman-residual model is a regression of the reward on 12
Gaussian kernels (width 0.08), fitted through :func:`statrl_drake.value.fit_q` under

- squared (the mean, pulled up by the outliers), absolute (the median), Huber (kappa = 0.5,
  in between),
- pinball tau = 0.1 and 0.9 (the book's sign convention: the 90th and 10th percentiles),
- deadzone epsilon = 0.3 (ignores residuals under 0.3: a tube, not a centre),
- Chebyshev (the mid-range of the worst residuals: dragged by the largest outlier),
- CVaR beta = 0.9 (the mean of the worst 10 % of absolute residuals: between absolute
  and Chebyshev).

Per loss the summary gives ``share_below`` (the fraction of samples under the fit: 0.9
for tau = 0.1 is the quantile property), ``mean_abs_residual``, ``max_abs_residual``
(smallest for Chebyshev), ``cvar90_abs_residual`` (smallest for CVaR beta = 0.9) and the
mean squared distance of the curve from the noise-free median ``sin(2 pi s)``.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats

NAME = "losses"
REPRODUCES = "§6.4: one noisy data set fitted under every loss (squared ... CVaR), side by side"
LOSS_SET: dict[str, tuple[str, dict | None]] = {
    "squared": ("squared", None),
    "absolute": ("absolute", None),
    "huber_kappa0.5": ("huber", {"kappa": 0.5}),
    "pinball_tau0.1": ("pinball", {"tau": 0.1}),
    "pinball_tau0.9": ("pinball", {"tau": 0.9}),
    "deadzone_eps0.3": ("deadzone", {"epsilon": 0.3}),
    "chebyshev": ("chebyshev", None),
    "cvar_beta0.9": ("cvar", {"beta": 0.9}),
}
GRID = np.linspace(0.0, 1.0, 101)


@dataclass
class Config:
    """Settings of the loss comparison."""

    n_trials: int = 10
    """Independent data sets."""
    n_samples: int = 400
    """Samples per data set."""
    outlier_prob: float = 0.1
    """Probability of an outlier per sample."""
    outlier_std: float = 2.0
    """Standard deviation of the (folded) Laplacian outliers."""
    lam: float = 1e-4
    """Ridge strength for every loss (keeps the 12-kernel fit well posed)."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2, n_samples=120)


def _features():
    from statrl_drake.features import GaussianKernel, StateActionCopy

    return StateActionCopy(GaussianKernel(np.linspace(0, 1, 12)[:, None], sigma=0.08), 1)


def data(config: Config, rng: np.random.Generator):
    """One-step episodes ``(s, a = 0, r)`` and the outlier mask."""
    from statrl_drake.data import Episodes

    s = rng.uniform(0.0, 1.0, config.n_samples)
    r = np.sin(2 * np.pi * s) + 0.3 * rng.standard_normal(config.n_samples)
    hit = rng.random(config.n_samples) < config.outlier_prob
    r = r + hit * np.abs(rng.laplace(0.0, config.outlier_std / np.sqrt(2), config.n_samples))
    states = np.stack([s, s], axis=1)[:, :, None]  # the next state does not matter at gamma 0
    episodes = Episodes(states, np.zeros((config.n_samples, 1), int), r[:, None], n_actions=1)
    return episodes, hit


def _tail_mean(a: np.ndarray, beta: float) -> float:
    k = max(1, int(np.ceil((1 - beta) * a.size)))
    return float(np.sort(a)[-k:].mean())


def run_trial(config: Config, seed: int, progress=None) -> dict:
    from statrl_drake.policies import UniformPolicy
    from statrl_drake.value import fit_q

    rng = np.random.default_rng(seed)
    episodes, hit = data(config, rng)
    features = _features()
    s = episodes.states[:, 0, 0]
    r = episodes.rewards[:, 0]
    out: dict = {"s": s.tolist(), "r": r.tolist(), "outlier": hit.tolist(), "fits": {}}
    for key, (loss, params) in LOSS_SET.items():
        fit = fit_q(episodes, features, UniformPolicy(1), 0.0, regularizer="ridge",
                    lam=config.lam, loss=loss, loss_params=params)  # fmt: skip
        q_data = features.q_values(s[:, None], fit.theta)[:, 0]
        q_grid = features.q_values(GRID[:, None], fit.theta)[:, 0]
        res = q_data - r
        out["fits"][key] = {
            "curve": q_grid.tolist(),
            "share_below": float(np.mean(r < q_data)),
            "mean_abs_residual": float(np.mean(np.abs(res))),
            "max_abs_residual": float(np.max(np.abs(res))),
            "cvar90_abs_residual": _tail_mean(np.abs(res), 0.9),
            "mse_to_median": float(np.mean((q_grid - np.sin(2 * np.pi * GRID)) ** 2)),
        }
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    stats = ("share_below", "mean_abs_residual", "max_abs_residual", "cvar90_abs_residual",
             "mse_to_median")  # fmt: skip
    out: dict = {"n_runs": len(trials), "losses": list(LOSS_SET)}
    for stat in stats:
        out[stat] = {k: float(np.mean([t["fits"][k][stat] for t in trials])) for k in LOSS_SET}
    # What each loss is for, checked on these runs.
    out["checks"] = {
        "pinball_tau0.1_is_the_90th_percentile": abs(out["share_below"]["pinball_tau0.1"] - 0.9)
        < 0.03,
        "pinball_tau0.9_is_the_10th_percentile": abs(out["share_below"]["pinball_tau0.9"] - 0.1)
        < 0.03,
        "absolute_is_the_median": abs(out["share_below"]["absolute"] - 0.5) < 0.03,
        "chebyshev_has_the_smallest_worst_residual": min(
            out["max_abs_residual"], key=out["max_abs_residual"].get
        )
        == "chebyshev",
        "cvar_has_the_smallest_tail_mean": min(
            out["cvar90_abs_residual"], key=out["cvar90_abs_residual"].get
        )
        == "cvar_beta0.9",
        "absolute_closer_to_median_than_squared": out["mse_to_median"]["absolute"]
        < out["mse_to_median"]["squared"],
    }
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    t = trials[0]
    s, r, hit = np.array(t["s"]), np.array(t["r"]), np.array(t["outlier"], dtype=bool)
    fig, axes = plt.subplots(2, 4, figsize=(14, 6), sharex=True, sharey=True)
    for ax, key in zip(axes.ravel(), LOSS_SET, strict=True):
        ax.plot(s[~hit], r[~hit], ".", color="0.6", ms=3)
        ax.plot(s[hit], r[hit], "x", color="tab:orange", ms=4)
        ax.plot(GRID, np.sin(2 * np.pi * GRID), "k--", lw=1)
        ax.plot(GRID, t["fits"][key]["curve"], "tab:blue", lw=2)
        f = t["fits"][key]
        ax.set_title(f"{key}\nbelow {f['share_below']:.2f}, max|e| {f['max_abs_residual']:.2f}",
                     fontsize=9)  # fmt: skip
        ax.set_ylim(-2.5, 5)
    for ax in axes[1]:
        ax.set_xlabel("state s")
    for ax in axes[:, 0]:
        ax.set_ylabel("reward / Q(s)")
    fig.suptitle("§6.4 losses on one data set (x: outliers; dashed: noise-free median)")
    path = pathlib.Path(out_dir) / f"{NAME}.png"
    stats.save_figure(fig, path, dpi=110)
    return [path]
