"""Figure 9.4: returns of the learned policies against the number of episodes N.

Book §9.2.4.4 on the 1-D task of §9.2.4.1 with ``T = 20``: REINFORCE, REINFORCE-OB
(:func:`~statrl_drake.search.reinforce.reinforce`, Gaussian policy ``a ~ N(mu s,
sigma^2)``), PGPE and PGPE-OB (:func:`~statrl_drake.search.pgpe.pgpe`, ``a = theta s``,
``theta ~ N(eta, tau^2)``) each run 50 policy updates with ``N`` episodes per update, for
every ``N`` of ``n_episodes``, from

- (a) a good initial policy: ``mu_0 = eta_0 ~ U[-1.6, -0.1]``;
- (b) a poor initial policy: ``mu_0 = eta_0 ~ U[-3.0, -0.1]``;

with ``sigma_0 = tau_0 = 1`` (the book's initial deviation in §9.2.4.3). One trial draws one
start per panel and runs every method and ``N`` from it; the figure shows the mean and
standard error over the 20 trials of the return of the learned policy. Because this task's
expected returns have closed forms, the return is computed exactly (``J(mu, sigma)`` or
``J(eta, tau)`` of the final parameters, :class:`~statrl_drake.envs.toy.LinearToyTask`)
instead of from test episodes; the summary also gives the return of the final *mean* policy
``a = mu s`` (``a = eta s``).

The book states neither the values of ``N`` nor a step size: ``N`` in {2, 3, 5, 7, 10, 15,
20} (``N = 1`` is degenerate for the optimal baselines: ``xi* = R_1`` zeroes the estimate),
and the normalised step of :func:`~statrl_drake.search.common.ascent_step`. A deviation
driven negative is set to 0.05 (§9.2.4.3).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import fig9_2, stats

from statrl_drake.envs.toy import LinearStateFeatures, LinearToyTask
from statrl_drake.policies import DeterministicLinearPolicy, GaussianLinearPolicy, GaussianPrior
from statrl_drake.search.pgpe import pgpe
from statrl_drake.search.reinforce import reinforce

NAME = "fig9_4"
REPRODUCES = (
    "Figure 9.4: returns of REINFORCE(-OB) and PGPE(-OB) after 50 updates vs N, from good and "
    "poor initial policies (T = 20)"
)

METHODS = fig9_2.METHODS
"""The four gradient estimators of Figure 9.2, name -> (family, baseline)."""
PANELS = ("good", "poor")


@dataclass
class Config:
    """Settings of Figure 9.4 (defaults: the book's protocol, our choice of N and step)."""

    n_trials: int = 20
    """Runs averaged per point."""
    n_episodes: tuple[int, ...] = (2, 3, 5, 7, 10, 15, 20)
    """The N on the x-axis."""
    n_iterations: int = 50
    horizon: int = 20
    good_range: tuple[float, float] = (-1.6, -0.1)
    """Initial mean parameter of panel (a)."""
    poor_range: tuple[float, float] = (-3.0, -0.1)
    """Initial mean parameter of panel (b)."""
    initial_deviation: float = 1.0
    learning_rate: float = 0.1
    """Length of each normalised step (the book gives none)."""
    gamma: float = 0.9

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2, n_episodes=(2, 5), n_iterations=5)


def _learn(config, env, family, baseline, mu0, n, rng) -> np.ndarray:
    """Final ``(mean, deviation)`` after ``n_iterations`` updates with ``n`` episodes each."""
    features = LinearStateFeatures()
    common = dict(
        n_iterations=config.n_iterations,
        n_episodes=n,
        horizon=config.horizon,
        gamma=config.gamma,
        learning_rate=config.learning_rate,
        baseline=baseline,
        rng=rng,
    )
    if family == "reinforce":
        policy = GaussianLinearPolicy(features, 1, [[mu0]], config.initial_deviation)
        return reinforce(env, policy, **common).final_params
    prior = GaussianPrior([mu0], config.initial_deviation)
    return pgpe(env, DeterministicLinearPolicy(features), prior, **common).final_params


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Both panels: one start each, every method and N from it."""
    env = LinearToyTask(gamma=config.gamma)
    start_seq, learn_seq = np.random.SeedSequence(seed).spawn(2)
    start_rng = np.random.default_rng(start_seq)
    out: dict = {}
    runs = [(p, m, n) for p in PANELS for m in METHODS for n in config.n_episodes]
    children = iter(learn_seq.spawn(len(runs)))
    for panel in PANELS:
        low, high = config.good_range if panel == "good" else config.poor_range
        mu0 = float(start_rng.uniform(low, high))
        out[panel] = {"initial_mean": mu0}
        for method, (family, baseline) in METHODS.items():
            returns, mean_returns, finals = [], [], []
            for n in config.n_episodes:
                rng = np.random.default_rng(next(children))
                mean, deviation = _learn(config, env, family, baseline, mu0, n, rng)
                if family == "reinforce":
                    j = env.expected_return_gaussian(mean, deviation, config.horizon)
                else:
                    j = env.expected_return_prior(mean, deviation, config.horizon)
                returns.append(float(j))
                mean_returns.append(float(env.expected_return_linear(mean, config.horizon)))
                finals.append([float(mean), float(deviation)])
            out[panel][method] = {
                "return": returns,
                "mean_policy_return": mean_returns,
                "final_params": finals,
            }
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    """Mean and standard error over trials of the final returns, per panel, method and N."""
    env = LinearToyTask(gamma=config.gamma)
    _, j_star = env.optimal_linear_gain(config.horizon)
    out: dict = {"n_episodes": list(config.n_episodes), "optimal_return": j_star}
    for panel in PANELS:
        out[panel] = {}
        for method in METHODS:
            r = np.array([t[panel][method]["return"] for t in trials])
            rm = np.array([t[panel][method]["mean_policy_return"] for t in trials])
            out[panel][method] = {
                "return_mean": r.mean(axis=0).tolist(),
                "return_se": stats.mean_se(r)[1].tolist(),
                "mean_policy_return_mean": rm.mean(axis=0).tolist(),
            }
        ranking = sorted(METHODS, key=lambda m: -np.mean(out[panel][m]["return_mean"]))
        out[panel]["ranking_by_average_return"] = ranking
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """Two panels as in the book: (a) good and (b) poor initial policies."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2))
    FigureCanvasAgg(fig)
    n = np.array(summary["n_episodes"])
    styles = {"REINFORCE": ":", "REINFORCE-OB": "-.", "PGPE": "--", "PGPE-OB": "-"}
    for i, (panel, title) in enumerate(
        [("good", "(a) Good initial policy"), ("poor", "(b) Poor initial policy")]
    ):
        ax = fig.add_subplot(1, 2, i + 1)
        for method in METHODS:
            cell = summary[panel][method]
            stats.errorbar(ax, n, cell["return_mean"], cell["return_se"], fmt=styles[method],
                           label=method)  # fmt: skip
        ax.axhline(summary["optimal_return"], color="0.5", lw=0.8, label="best linear policy")
        ax.set_xlabel("number of episodes N")
        ax.set_ylabel("return of the learned policy")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    fig.axes[0].legend(fontsize=8)
    fig.suptitle(
        f"Figure 9.4: mean and standard error over {len(trials)} runs "
        f"(T = {config.horizon}, {config.n_iterations} updates)"
    )
    return [stats.save_figure(fig, pathlib.Path(out_dir) / "fig9_4.png")]
