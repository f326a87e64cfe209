"""Figure 4.4: SRPI against fixed nu = 0 and nu = 1 on the 10-state chain walk.

§4.4.2: N = 5 or 10 episodes of T = 10 steps per round on the 10-state chain walk of
Fig. 4.1, three Gaussian kernels (sigma 10, as in §4.2.4) centred on states drawn at random in
each trial, Gibbs improvement with tau = 2L, 30 runs; the three learners and the temperature
are described in :mod:`statrl_drake.experiments._ch4`. Performance is the expected
discounted return over the training horizon, exact from the MDP (the book used test
episodes).

The book's reading: SRPI learns stably and fastest, nu = 0 saturates early, nu = 1 improves
but lags behind SRPI. The summary tests SRPI's final and mean-over-rounds returns against
each fixed nu (paired one-sided t-tests) and whether each learner still improves after the
middle round. Figure 4.5 (the chosen nu) is the same run: ``statrl run fig4_5``.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _ch4, stats

from statrl_drake.value import NU_GRID

NAME = "fig4_4"
REPRODUCES = "Figure 4.4: SRPI vs nu=0 and nu=1, return vs total episodes, chain walk, N=5/10"


@dataclass
class Config:
    """Settings of Figures 4.4 and 4.5 (defaults: the book's protocol)."""

    n_trials: int = 30
    """Independent runs (the book: 30)."""
    n_per_round: tuple[int, ...] = (5, 10)
    """Episodes collected per round N (the book's two panels)."""
    n_iterations: int = 10
    """Policy-iteration rounds L (not stated in the book; our choice)."""
    horizon: int = 10
    """Steps per episode T."""
    n_kernels: int = 3
    """Gaussian kernels, centres drawn at random from the states in each trial."""
    sigma: float = 10.0
    """Kernel width (that of §4.2.4)."""
    tau_per_round: float = 2.0
    """Gibbs temperature ``tau = tau_per_round * L`` (the book: 2L), or its inverse."""
    temperature: str = "book"
    """``"book"``: tau = 2L as printed, the policy grows more random every round;
    ``"inverse"``: tau = 1 / (2L), greedier every round."""
    nus: tuple[float, ...] = NU_GRID
    """IWCV's candidates."""
    n_folds: int = 5
    """Folds of IWCV."""
    methods: tuple[str, ...] = _ch4.METHODS
    """Learners: ``nu0``, ``nu1``, ``srpi``."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2, n_iterations=3, nus=(0.0, 0.5, 1.0))


def temperature(config: Config):
    c = config.tau_per_round
    if config.temperature == "book":
        return lambda it: c * it
    if config.temperature == "inverse":
        return lambda it: 1.0 / (c * it)
    raise ValueError(f"temperature must be 'book' or 'inverse', got {config.temperature!r}")


def run_trial(config: Config, seed: int, progress=None) -> dict:
    from statrl_drake.envs import chain_walk_ch4
    from statrl_drake.features import GaussianKernel, StateActionCopy

    mdp = chain_walk_ch4()
    out = {}
    for k, n in enumerate(config.n_per_round):
        rng = np.random.default_rng([seed, k])
        centers = np.sort(rng.choice(mdp.n_states, config.n_kernels, replace=False) + 1.0)
        features = StateActionCopy(GaussianKernel(centers, config.sigma), 2)
        initial_theta = rng.normal(size=features.n_features)
        collect_seed = int(rng.integers(2**63))

        def make_collect(n=n, collect_seed=collect_seed):
            collect_rng = np.random.default_rng(collect_seed)
            return lambda policy, it: mdp.rollout(policy, n, config.horizon, collect_rng)

        exact = lambda p: mdp.expected_return(p, horizon=config.horizon)  # noqa: E731
        out[str(n)] = _ch4.run_learners(config, features, mdp.gamma, make_collect, exact,
                                        temperature(config), initial_theta, seed)  # fmt: skip
        out[str(n)]["centers"] = centers.tolist()
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    """Keyed by N: ``returns[N][method]``, ``returns_se``, ``nu_mean[N]``, ``total_episodes[N]``."""
    out: dict = {"n_per_round": list(config.n_per_round), "methods": list(config.methods)}
    for key in ("returns", "returns_se", "final", "nu_mean", "nu_se", "total_episodes"):
        out[key] = {}
    claims = []
    for n in config.n_per_round:
        per = [t[str(n)] for t in trials]
        s = _ch4.summarize_curves(config.methods, per, n)
        for key in ("returns", "returns_se", "final", "total_episodes", "nu_mean", "nu_se"):
            if key in s:
                out[key][str(n)] = s[key]
        claims += _ch4.curve_claims(config.methods, per, f"N={n}")
    out["claims"] = claims
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    ns = summary["n_per_round"]
    fig, axes = plt.subplots(1, len(ns), figsize=(5.2 * len(ns), 3.9), squeeze=False)
    for ax, n in zip(axes[0], ns, strict=True):
        part = {k: summary[k][str(n)] for k in ("returns", "returns_se", "total_episodes")}
        _ch4.plot_returns(
            ax,
            part,
            summary["methods"],
            f"N = {n} episodes per round",
            f"expected discounted return (T = {config.horizon})",
        )
    fig.suptitle(f"Sample-reuse policy iteration, chain walk, {len(trials)} runs")
    return [stats.save_figure(fig, pathlib.Path(out_dir) / "fig4_4.png")]
