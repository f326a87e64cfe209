"""Shared parts of the chapter-5 experiments: J vs G on the chain walk, active policy iteration.

**Sampling-policy design** (§5.1.5; Figures 5.3 and 5.4). The 10-state chain walk of Fig. 5.1
(success 0.8, ``r = f(s')`` with the profile of
:func:`~statrl_drake.envs.chain.chain_reward_profile_ch5`, gamma 0.9, uniform start), the
book's 12 bases (Gaussian kernels of width 1.5 at states 1, 3, 5, 7, 9 and a constant, copied
over the two actions). Three evaluation policies, each the epsilon = 0.1 version of a letter
policy. The book prints ``RRRRRRRRRR`` with 10 letters but ``RLLLLLRRR`` and ``LLLLRRRRR``
with 9 for a 10-state chain; we read the missing tenth letter as ``R`` (at the right end
both letters lead to the higher bump, and ``R`` there keeps the agent on it), giving
``RLLLLLRRRR`` and ``LLLLRRRRRR``. Candidates ``k = 1..10`` are the epsilon = ``k / 10``
versions of the same letters. Per trial and evaluation policy: ``J_k`` averaged over 5
reward-free draws of ``N = 10`` episodes of ``T = 10`` per candidate
(:func:`~statrl_drake.value.active.estimate_j`), and ``G_k``, the exact generalisation error
(eq. 4.1, from the MDP) of the fit ``L-hat_k r`` on a fresh set of ``N`` episodes with
rewards of candidate ``k`` (the data step 7 of §5.1.4 collects). AL takes ``argmin_k J_k``,
PL ``k = 1``, OPT the trial's ``argmin_k G_k``.

**Active policy iteration** (§5.2.2; Figure 5.5). The same chain and bases; 7 rounds of
:func:`~statrl_drake.value.active.active_policy_iteration`, ``T = 10``. The book lists six
numbers for seven rounds, ``{5, 5, 3, 3, 1, 1}`` ("decreasing N") and ``{3, 3, 3, 3, 3, 3}``
("fixed N"); we read them as ``(5, 5, 3, 3, 3, 1, 1)`` and ``(3,) * 7``, which keeps the two
budgets equal (21 episodes), as the book's ball-batting schedules are (49 each).
Performance of a policy is its expected discounted return over 50 steps from the uniform
start, computed exactly from the MDP (the book averages 50 test episodes of 50 steps, whose
mean this is). AL and PL of one trial and strategy share the collection seed.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats
from statrl_drake.experiments.stats import mean_se, pyplot, save_figure

from statrl_drake.value import IllConditionedWarning

EVALUATION_POLICIES: tuple[str, ...] = ("RRRRRRRRRR", "RLLLLLRRRR", "LLLLRRRRRR")
"""The three base policies of §5.1.5 (see the module docstring for the tenth letter)."""
G_METHODS = ("AL", "PL", "OPT")
PI_METHODS = ("AL", "PL")
STRATEGIES = ("decreasing", "fixed")
QUANTILES = (5, 25, 50, 75, 95)
ALPHA = 0.01
"""The book's t-test level (§5.2.2, §5.3)."""


def chain_features():
    """The book's 12 bases of §5.1.5: kernels at 1, 3, 5, 7, 9 (width 1.5) and a constant."""
    from statrl_drake.features import (
        ConstantFeature,
        FeatureConcat,
        GaussianKernel,
        StateActionCopy,
    )

    kernel = GaussianKernel(np.array([1.0, 3.0, 5.0, 7.0, 9.0]), 1.5)
    return StateActionCopy(FeatureConcat([kernel, ConstantFeature()]), 2)


# ---------------------------------------------------------------- J vs G
@dataclass
class DesignConfig:
    """Settings of Figures 5.3 and 5.4 (defaults: the book's protocol)."""

    n_trials: int = 100
    """Independent trials (the book: 100)."""
    policies: tuple[str, ...] = EVALUATION_POLICIES
    """Base letter policies; each is evaluated at epsilon = ``eval_epsilon``."""
    eval_epsilon: float = 0.1
    """Epsilon of the evaluation policies."""
    epsilons: tuple[float, ...] = tuple(round(0.1 * k, 1) for k in range(1, 11))
    """Candidates' epsilons, ``k / 10`` for ``k = 1..10``."""
    n_episodes: int = 10
    """Episodes per candidate N."""
    horizon: int = 10
    """Steps per episode T."""
    n_draws: int = 5
    """Reward-free draws J is averaged over."""
    delta: float = 1e-3
    """Added to the diagonal before inverting."""

    def quick(self) -> DesignConfig:
        return dataclasses.replace(self, n_trials=3, epsilons=(0.1, 0.5, 1.0), n_draws=2)


def design_trial(config: DesignConfig, seed: int) -> dict:
    """``J`` and ``G`` of every candidate for every evaluation policy, one trial."""
    from statrl_drake.envs import chain_walk_ch5
    from statrl_drake.envs.chain import chain_policy
    from statrl_drake.policies import TabularPolicy
    from statrl_drake.value import generalization_error
    from statrl_drake.value.active import estimate_j, weighted_fit

    mdp = chain_walk_ch5()
    features = chain_features()
    out = {}
    for i, letters in enumerate(config.policies):
        rng = np.random.default_rng([seed, i])
        policy = TabularPolicy(chain_policy(letters, config.eval_epsilon))
        candidates = [TabularPolicy(chain_policy(letters, e)) for e in config.epsilons]

        def draw(candidate, k, r, rng=rng):
            return mdp.rollout(candidate, config.n_episodes, config.horizon, rng)

        j = estimate_j(
            features, policy, candidates, draw, mdp.gamma, config.n_draws, delta=config.delta
        )
        g = []
        for candidate in candidates:
            data = mdp.rollout(candidate, config.n_episodes, config.horizon, rng)
            theta = weighted_fit(data, features, policy, mdp.gamma, config.delta)
            g.append(generalization_error(mdp, features, policy, theta, config.horizon))
        g = np.array(g)
        k_opt = int(np.argmin(g))
        out[letters] = {
            "G": g.tolist(),
            "J": j.j.tolist(),
            "k_AL": j.best + 1,
            "k_OPT": k_opt + 1,
            "G_AL": float(g[j.best]),
            "G_PL": float(g[0]),
            "G_OPT": float(g[k_opt]),
        }
    return out


def summarize_design(config: DesignConfig, trials: list[dict]) -> dict:
    """``G``/``J`` (and ``_sd``) per evaluation policy and candidate; ``G_quantiles`` per
    policy and method; ``G_methods`` means; ``k_AL`` histogram; trend and AL-vs-PL claims."""
    from scipy import stats as scipy_stats

    out: dict = {"policies": list(config.policies), "epsilons": list(config.epsilons)}
    for key in ("G", "G_sd", "J", "J_sd", "G_quantiles", "G_methods", "k_AL_counts"):
        out[key] = {}
    claims = []
    for letters in config.policies:
        per = [t[letters] for t in trials]
        g, j = np.array([p["G"] for p in per]), np.array([p["J"] for p in per])
        out["G"][letters], out["J"][letters] = g.mean(0).tolist(), j.mean(0).tolist()
        ddof = 1 if len(per) > 1 else 0
        out["G_sd"][letters], out["J_sd"][letters] = (
            g.std(0, ddof=ddof).tolist(),
            j.std(0, ddof=ddof).tolist(),
        )
        values = {m: [p[f"G_{m}"] for p in per] for m in G_METHODS}
        out["G_quantiles"][letters] = {
            m: dict(zip(map(str, QUANTILES), np.percentile(v, QUANTILES).tolist(), strict=True))
            for m, v in values.items()
        }
        out["G_methods"][letters] = {m: float(np.mean(v)) for m, v in values.items()}
        counts = np.bincount([p["k_AL"] for p in per], minlength=len(config.epsilons) + 1)
        out["k_AL_counts"][letters] = counts[1:].tolist()
        if len(config.epsilons) > 2:
            rho, p = scipy_stats.spearmanr(g.mean(0), j.mean(0))
            one_sided = p / 2 if rho > 0 else 1 - p / 2
            claims.append(
                {
                    "claim": f"{letters}: mean J follows mean G over k (Spearman rho > 0)",
                    "spearman_rho": float(rho),
                    "p_value": float(one_sided),
                    "alpha": stats.ALPHA,
                    "verdict": "supported" if one_sided < stats.ALPHA else "not significant",
                }
            )
        claims.append(
            stats.paired(
                values["PL"], values["AL"], f"{letters}: AL's G below PL's", "G_PL", "G_AL"
            )
        )
    out["claims"] = claims
    return out


# ---------------------------------------------------------------- active PI
@dataclass
class ChainPIConfig:
    """Settings of Figure 5.5 (defaults: the book's protocol)."""

    n_trials: int = 1000
    """Independent trials (the book: 1000)."""
    decreasing: tuple[int, ...] = (5, 5, 3, 3, 3, 1, 1)
    """Episodes per round of the "decreasing N" strategy (see the module docstring)."""
    fixed: tuple[int, ...] = (3, 3, 3, 3, 3, 3, 3)
    """Episodes per round of the "fixed N" strategy."""
    horizon: int = 10
    """Steps per training episode T."""
    test_horizon: int = 50
    """Steps of the (exact) performance measure."""
    epsilon: float = 0.15
    """Round l's evaluation policy is epsilon-greedy with ``epsilon / l``."""
    n_draws: int = 5
    """Reward-free draws J is averaged over."""
    nus: tuple[float, ...] = tuple(round(0.1 * i, 1) for i in range(11))
    """IWCV's flattening candidates (SRPI)."""
    n_folds: int = 5
    """Folds of IWCV."""
    methods: tuple[str, ...] = PI_METHODS
    """``AL`` (active) and ``PL`` (passive)."""

    def quick(self) -> ChainPIConfig:
        return dataclasses.replace(
            self, n_trials=2, decreasing=(5, 3, 1), fixed=(3, 3, 3), n_draws=2, nus=(0.0, 1.0)
        )


def run_strategies(config, seed: int, features, gamma, make_collect, evaluate, progress=None):
    """AL and PL under both schedules; ``make_collect(strategy)`` gives a fresh collector
    (same random stream for AL and PL), ``evaluate(policy)`` a policy's performance."""
    from statrl_drake.value.active import active_policy_iteration

    schedules = {"decreasing": config.decreasing, "fixed": config.fixed}
    total = len(STRATEGIES) * len(config.methods) * max(len(s) for s in schedules.values())
    done = [0]

    def tick(round_, n_rounds):
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    out: dict = {}
    for si, strategy in enumerate(STRATEGIES):
        out[strategy] = {}
        for method in config.methods:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", IllConditionedWarning)
                result = active_policy_iteration(
                    features,
                    gamma,
                    make_collect(strategy),
                    schedules[strategy],
                    active=method == "AL",
                    epsilon=config.epsilon,
                    n_draws=config.n_draws,
                    nus=config.nus,
                    n_folds=config.n_folds,
                    rng=np.random.default_rng([seed, si, 1]),
                    progress=tick,
                )
            out[strategy][method] = {
                "returns": [evaluate(p) for p in result.srpi.policies],
                "initial": evaluate(result.srpi.evaluated[0]),
                "chosen": result.chosen,
                "sampling_epsilon": result.sampling_epsilon,
                "nus": result.srpi.nus,
                "theta": result.srpi.theta.tolist(),
                "epsilon": result.srpi.policy.epsilon,
            }
    return out


def chain_pi_trial(config: ChainPIConfig, seed: int, progress=None) -> dict:
    from statrl_drake.envs import chain_walk_ch5

    mdp = chain_walk_ch5()

    def make_collect(strategy):
        rng = np.random.default_rng([seed, STRATEGIES.index(strategy)])
        return lambda policy, n: mdp.rollout(policy, n, config.horizon, rng)

    return run_strategies(
        config,
        seed,
        chain_features(),
        mdp.gamma,
        make_collect,
        lambda p: mdp.expected_return(p, horizon=config.test_horizon),
        progress,
    )


def summarize_pi(config, trials: list[dict]) -> dict:
    """``returns`` method -> strategy -> mean per iteration, ``returns_se``, ``t_test_p``
    strategy -> one-sided paired p of AL > PL after the last round; claims at 1 %."""
    out: dict = {"methods": list(config.methods), "strategies": list(STRATEGIES)}
    for key in ("returns", "returns_se", "final", "chosen_counts", "initial"):
        out[key] = {m: {} for m in config.methods}
    out["t_test_p"], out["claims"] = {}, []
    for strategy in STRATEGIES:
        for m in config.methods:
            curves = [t[strategy][m]["returns"] for t in trials]
            mean, se = mean_se(curves)
            out["returns"][m][strategy], out["returns_se"][m][strategy] = (
                mean.tolist(),
                se.tolist(),
            )
            out["final"][m][strategy] = float(mean[-1])
            out["initial"][m][strategy] = float(
                np.mean([t[strategy][m]["initial"] for t in trials])
            )
            chosen = np.concatenate([t[strategy][m]["chosen"] for t in trials])
            out["chosen_counts"][m][strategy] = np.bincount(chosen, minlength=4).tolist()
        if {"AL", "PL"} <= set(config.methods):
            al = [t[strategy]["AL"]["returns"][-1] for t in trials]
            pl = [t[strategy]["PL"]["returns"][-1] for t in trials]
            claim = stats.paired(
                al, pl, f"{strategy} N: AL's performance after the last round above PL's",
                "AL", "PL", alpha=ALPHA,
            )  # fmt: skip
            out["t_test_p"][strategy] = claim["p_value"]
            out["claims"].append(claim)
    for m in config.methods:
        dec = [t["decreasing"][m]["returns"][-1] for t in trials]
        fix = [t["fixed"][m]["returns"][-1] for t in trials]
        out["claims"].append(
            stats.paired(
                dec,
                fix,
                f"{m}: decreasing N above fixed N after the last round",
                "decreasing",
                "fixed",
                alpha=ALPHA,
            )  # fmt: skip
        )
    return out


# ---------------------------------------------------------------- figures
def plot_pi(summary: dict, title: str, ylabel: str, path) -> list:
    """The book's layout: AL solid, PL dotted, both strategies on one axis."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    colors = {"decreasing": "C0", "fixed": "C3"}
    for strategy in summary["strategies"]:
        for m in summary["methods"]:
            y = summary["returns"][m][strategy]
            ax.errorbar(
                np.arange(1, len(y) + 1),
                y,
                yerr=summary["returns_se"][m][strategy],
                fmt="-" if m == "AL" else ":",
                color=colors[strategy],
                marker="o" if m == "AL" else "s",
                ms=3,
                capsize=2,
                label=f"{m}, {strategy} N",
            )
    ax.set_xlabel("iteration")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, path)
    return [path]
