"""Figure 4.2: true generalisation error G and its 5-fold IWCV estimate against nu.

§4.2.4 and §4.3.2 on the 10-state chain walk of Fig. 4.1 (success 0.9, reward on arriving at
either end, gamma 0.9, uniform start), six basis functions (Gaussian kernels, sigma 10,
centred on states 1, 5 and 10, copied over the two actions). Each trial draws a sampling
policy and a current policy at random; for each ``N`` in 10, 30, 50 it collects ``N``
episodes of ``T = 10`` steps with the sampling policy, fits ``theta-hat_AIW`` (Bellman
residual) for every ``nu`` in the grid on all of them and records its true generalisation
error G (eq. 4.1, exact from the MDP, where the book used test episodes), and the 5-fold
IWCV estimate of every ``nu``; AIW+IWCV is the fit at IWCV's choice. "Random" policies are
not specified further in the book or in Hachiya et al. (2009); we draw ``pi(L | s)``
uniformly on ``[0, 1]`` independently in every state, for both policies (they differ with
probability one). Figure 4.3 (:mod:`statrl_drake.experiments.fig4_3`) runs the same trials
over more ``N``.

The book's reading: for N = 50, G falls as nu grows (consistency wins); for N = 30 the best
nu is about 0.7 and nu = 1 does poorly; for N = 10 the best is about 0.4 and nu = 1 is worse
than nu = 0; the IWCV estimate follows G's trend. The summary tests these on the runs:
paired one-sided t-tests of G at the named nu, and the Spearman correlation between the mean
IWCV and mean G curves over nu.

Measured (the book's 50 runs, ``statrl run fig4_2``): at N = 50 G at nu = 1 is below G at
nu = 0 by 0.008 +- 0.006 (p = 0.076, not significant), and several claims at N = 10 and 30
are not significant either. Why, measured on 500 further runs (seeds 10000-10499, the
protocol unchanged, 84 CPU s for N = 50, 100, 200 and 48 s for N = 10, 30):

- at N = 50 it is power. Over 500 runs G(nu=0) - G(nu=1) = +0.0111 +- 0.0037 (p = 0.0014,
  supported); nu = 1 is the better of the two in 70 % of the runs (median difference
  +0.008), but the per-run differences are heavy-tailed (sd 0.082; one run -1.53, where a
  few per-decision weight products dominate the nu = 1 fit), so the effect is 0.13 sd and
  80 % power at 5 % needs about 340 runs. The first 50 of these 500 runs give -0.019 +-
  0.031. A signed-rank test on the book's 50 stored runs already gives p = 0.011.
- the shape differs from the book's at N = 50, and that is not power: the mean G curve is
  U-shaped, lowest at nu = 0.6 (0.0733, against 0.0800 at nu = 1; G(0.7) - G(1) = -0.0062
  +- 0.0018), where the book's keeps falling to nu = 1. The minimum moves towards 1 only
  slowly: nu = 0.8 at N = 100 (0.0662 against 0.0684 at nu = 1) and at N = 200 (0.0630
  against 0.0653). So this chain at N = 50 behaves like the book's N = 30. The likely
  cause is how far apart the two random policies are, which the book leaves open. With
  ours, the second moment of the per-step weight under the sampling policy has a median of
  2.9 (10-90 %: 1.7-8.7), so a ten-step product has a median of about 4e4. The half of the
  runs with the milder weights (per-step second moment at most 2.1) has its minimum at
  nu = 0.7, the other half at 0.6.
- at N = 10 and 30, 500 runs make the book's readings significant, except one: N = 10, nu =
  0 below nu = 1 (-0.039 +- 0.009, p = 8e-6); N = 30, nu = 0.7 below nu = 1 (-0.0079 +-
  0.0012) and below nu = 0 (-0.013 +- 0.002, p = 2e-12). The exception is N = 10, nu = 0.4
  below nu = 0 (-0.0026 +- 0.0021, p = 0.11), where the curve is lowest at nu = 0.2 and
  nearly flat over 0-0.4 (0.1221, 0.1170, 0.1195 at 0, 0.2, 0.4).
"""

from __future__ import annotations

import dataclasses
import pathlib
import warnings
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats
from statrl_drake.experiments.stats import mean_se

from statrl_drake.value import NU_GRID, IllConditionedWarning

NAME = "fig4_2"
REPRODUCES = "Figure 4.2: true G and 5-fold IWCV estimate vs flattening nu, chain walk, N=10/30/50"

G_METHODS = ("niw", "piw", "aiw_iwcv")
G_LABELS = {"niw": "NIW (nu = 0)", "piw": "PIW (nu = 1)", "aiw_iwcv": "AIW + IWCV"}


def _nu_key(nu: float) -> str:
    return f"{nu:.1f}" if round(nu, 1) == nu else repr(float(nu))


@dataclass
class Config:
    """Settings of Figures 4.2 and 4.3 (defaults: the book's protocol)."""

    n_trials: int = 50
    """Random pairs of sampling and current policy (the book: 50)."""
    n_episodes: tuple[int, ...] = (10, 30, 50)
    """Training set sizes N."""
    horizon: int = 10
    """Steps per episode T."""
    nus: tuple[float, ...] = NU_GRID
    """Flattening parameters compared (and IWCV's candidates)."""
    n_folds: int = 5
    """Folds of IWCV."""
    sigma: float = 10.0
    """Kernel width."""
    centers: tuple[float, ...] = (1.0, 5.0, 10.0)
    """Kernel centres (states)."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2, n_episodes=(10,), nus=(0.0, 0.5, 1.0))


def _random_table(rng: np.random.Generator, n_states: int) -> np.ndarray:
    p_left = rng.uniform(size=n_states)
    return np.column_stack([p_left, 1.0 - p_left])


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """G and IWCV of AIW for every ``nu`` and ``N``, one random pair of policies."""
    from statrl_drake.envs import chain_walk_ch4
    from statrl_drake.features import GaussianKernel, StateActionCopy
    from statrl_drake.policies import TabularPolicy
    from statrl_drake.value import ReuseStore, generalization_error

    rng = np.random.default_rng(seed)
    mdp = chain_walk_ch4()
    features = StateActionCopy(GaussianKernel(np.array(config.centers), config.sigma), 2)
    sampling = TabularPolicy(_random_table(rng, mdp.n_states))
    current = TabularPolicy(_random_table(rng, mdp.n_states))
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        for n in config.n_episodes:
            store = ReuseStore(features)
            store.add(mdp.rollout(sampling, n, config.horizon, rng))
            cv = store.iwcv(current, mdp.gamma, config.nus, config.n_folds, rng)
            g = [
                generalization_error(mdp, features, current, th, config.horizon) for th in cv.thetas
            ]
            best = list(cv.nus).index(cv.best_nu)
            out[str(n)] = {
                "G": g,
                "G_iwcv": cv.scores.tolist(),
                "nu_iwcv": cv.best_nu,
                "G_aiw_iwcv": g[best],
            }
    return out


def _per_nu(config, trials, n, key):
    values = np.array([t[str(n)][key] for t in trials])
    mean, se = mean_se(values)
    return values, mean, se


def tables(config: Config, trials: list[dict]) -> dict:
    """``G`` / ``G_iwcv`` keyed by N then nu; ``G_methods`` keyed by N then NIW/PIW/AIW+IWCV."""
    from scipy import stats as scipy_stats

    nus = [_nu_key(v) for v in config.nus]
    out: dict = {"n_episodes": list(config.n_episodes), "nus": nus}
    for key in ("G", "G_se", "G_iwcv", "G_iwcv_se", "G_methods", "G_methods_se", "nu_iwcv"):
        out[key] = {}
    out["iwcv_trend"] = {}
    for n in config.n_episodes:
        _, g, g_se = _per_nu(config, trials, n, "G")
        _, cv, cv_se = _per_nu(config, trials, n, "G_iwcv")
        out["G"][str(n)] = dict(zip(nus, g.tolist(), strict=True))
        out["G_se"][str(n)] = dict(zip(nus, g_se.tolist(), strict=True))
        out["G_iwcv"][str(n)] = dict(zip(nus, cv.tolist(), strict=True))
        out["G_iwcv_se"][str(n)] = dict(zip(nus, cv_se.tolist(), strict=True))
        per = method_values(config, trials, n)
        out["G_methods"][str(n)] = {m: float(np.mean(v)) for m, v in per.items()}
        out["G_methods_se"][str(n)] = {m: mean_se(v)[1] for m, v in per.items()}
        out["nu_iwcv"][str(n)] = float(np.mean([t[str(n)]["nu_iwcv"] for t in trials]))
        if len(nus) > 2:
            rho, p = scipy_stats.spearmanr(g, cv)
            out["iwcv_trend"][str(n)] = {"spearman_rho": float(rho), "p_value": float(p)}
    return out


def method_values(config, trials, n) -> dict:
    """Per-trial G of NIW, PIW (if their nu was run) and AIW+IWCV for ``N = n``."""
    g = np.array([t[str(n)]["G"] for t in trials])
    nus = list(config.nus)
    per = {"aiw_iwcv": [t[str(n)]["G_aiw_iwcv"] for t in trials]}
    if 0.0 in nus:
        per["niw"] = g[:, nus.index(0.0)].tolist()
    if 1.0 in nus:
        per["piw"] = g[:, nus.index(1.0)].tolist()
    return {m: per[m] for m in G_METHODS if m in per}


def g_at(config, trials, n, nu) -> list[float] | None:
    """Per-trial G of AIW at ``nu`` for ``N = n`` (``None`` if not run)."""
    if n not in config.n_episodes or nu not in config.nus:
        return None
    index = list(config.nus).index(nu)
    return [t[str(n)]["G"][index] for t in trials]


def lower_g(config, trials, n, nu_hi, nu_lo, claim) -> dict | None:
    """The claim "G at ``nu_lo`` is below G at ``nu_hi``" for ``N = n`` (paired test)."""
    hi, lo = g_at(config, trials, n, nu_hi), g_at(config, trials, n, nu_lo)
    if hi is None or lo is None:
        return None
    return stats.paired(hi, lo, claim, f"G(nu={nu_hi})", f"G(nu={nu_lo})")


def trend_claim(summary: dict, n) -> dict | None:
    trend = summary["iwcv_trend"].get(str(n))
    if trend is None:
        return None
    rho, p = trend["spearman_rho"], trend["p_value"]
    one_sided = p / 2 if rho > 0 else 1 - p / 2
    verdict = (
        "supported"
        if one_sided < stats.ALPHA
        else ("contradicted" if rho < 0 and p / 2 < stats.ALPHA else "not significant")
    )
    return {
        "claim": f"N={n}: mean IWCV follows mean G over nu (Spearman rho > 0)",
        "spearman_rho": rho,
        "p_value": one_sided,
        "alpha": stats.ALPHA,
        "verdict": verdict,
    }


def summarize(config: Config, trials: list[dict]) -> dict:
    out = tables(config, trials)
    candidates = [
        lower_g(config, trials, 50, 0.0, 1.0, "N=50: G at nu=1 below G at nu=0"),
        lower_g(config, trials, 30, 1.0, 0.7, "N=30: G at nu=0.7 below G at nu=1"),
        lower_g(config, trials, 30, 0.0, 0.7, "N=30: G at nu=0.7 below G at nu=0"),
        lower_g(config, trials, 10, 1.0, 0.0, "N=10: G at nu=0 below G at nu=1"),
        lower_g(config, trials, 10, 0.0, 0.4, "N=10: G at nu=0.4 below G at nu=0"),
        lower_g(config, trials, 10, 1.0, 0.4, "N=10: G at nu=0.4 below G at nu=1"),
    ]
    candidates += [trend_claim(out, n) for n in config.n_episodes]
    out["claims"] = [c for c in candidates if c is not None]
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    ns = summary["n_episodes"]
    fig, axes = plt.subplots(len(ns), 2, figsize=(9.0, 2.9 * len(ns)), squeeze=False)
    nus = [float(v) for v in summary["nus"]]
    for row, n in zip(axes, sorted(ns, reverse=True), strict=True):
        for ax, key, title in ((row[0], "G", "true G"), (row[1], "G_iwcv", "5-fold IWCV estimate")):
            mean = [summary[key][str(n)][k] for k in summary["nus"]]
            se = [summary[key + "_se"][str(n)][k] for k in summary["nus"]]
            stats.errorbar(ax, nus, mean, se)
            ax.set_title(f"{title}, N = {n}")
            ax.set_xlabel("flattening parameter nu")
            ax.set_ylabel("generalisation error")
            ax.grid(alpha=0.3)
    fig.suptitle(f"AIW on the 10-state chain walk, T = {config.horizon}, {len(trials)} trials")
    return [stats.save_figure(fig, pathlib.Path(out_dir) / "fig4_2.png")]
