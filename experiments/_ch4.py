"""The learners and curves shared by the SRPI experiments of chapter 4 (Figures 4.4, 4.5,
4.7 and 4.11; their settings, tasks and trials are in those files).

**SRPI curves** (§4.4.2, §4.5). Each trial runs three learners from the same random initial
policy and the same collection seed: SRPI (``nu`` by 5-fold IWCV over the book's grid every
round) and the two fixed flattenings ``nu = 0`` (all samples pooled without weights) and
``nu = 1`` (per-decision weights), Gibbs improvement with the book's temperature
(``tau = 2L`` on the chain walk, ``tau = L`` on the pendulum and mountain car). The random
initial policy, which the book does not specify, is a Gibbs policy (``tau = 1``) over the
task's features with weights drawn from ``N(0, 1)``. Performance is the expected discounted
return of the policy learned after each round (``gamma``-discounted over the training
horizon ``T``); the first point, at 0 episodes, is the initial policy.

The temperature. The book's schedules raise ``tau`` every round, so the Gibbs policies grow
more random as learning goes on, and no learner can show the rising curves of the book's
figures. Measured with the book's schedule (``temperature="book"``, the default): on the
chain walk (30 runs, N = 5) the expected return falls from 1.98 (the random initial
policies) to 1.36 for all three learners (uniform actions: 1.30); on the Drake pendulum and
mountain car (2 runs each) the test return peaks after round 1 and falls back.
``temperature="inverse"`` (``tau = 1 / (2L)`` on the chain walk, ``1 / L`` on the Drake tasks)
makes the policies greedier every round instead, and there the learners do learn (chain
walk, 30 runs, N = 5: 1.98 -> 3.79 for nu = 0, 4.38 for nu = 1, 4.08 for SRPI).
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np
from statrl_drake.experiments import stats
from statrl_drake.experiments.stats import mean_se

from statrl_drake.value import IllConditionedWarning

METHODS = ("nu0", "nu1", "srpi")
METHOD_NU = {"nu0": 0.0, "nu1": 1.0, "srpi": "iwcv"}
LABELS = {"nu0": "nu = 0 (NIW)", "nu1": "nu = 1 (PIW)", "srpi": "SRPI (nu by IWCV)"}


# ---------------------------------------------------------------- SRPI learners
def run_learners(config, features, gamma, make_collect, evaluate, tau, initial_theta, seed,
                 progress=None) -> dict:  # fmt: skip
    """The learners ``config.methods`` from one initial policy, ``config.n_iterations``
    rounds each, SRPI's ``nu`` chosen from ``config.nus`` by ``config.n_folds``-fold IWCV
    (the fields of the chain-walk and Drake SRPI Configs alike); ``make_collect()`` gives
    each a collector with the same random stream, ``evaluate(policy)`` the performance of a
    policy, ``tau(round)`` the Gibbs temperature.

    ``progress(done, total)`` (optional) is told of every collection round and every
    evaluation: ``total = len(methods) * (2 * n_iterations + 1)``."""
    from statrl_drake.policies import GibbsPolicy
    from statrl_drake.value import srpi

    n_iterations, methods, nus, n_folds = (
        config.n_iterations, config.methods, config.nus, config.n_folds
    )  # fmt: skip

    total = len(methods) * (2 * n_iterations + 1)
    steps = itertools.count(1)

    def tick() -> None:
        if progress is not None:
            progress(next(steps), total)

    def counted(collect):
        def collect_and_tick(policy, iteration):
            batch = collect(policy, iteration)
            tick()
            return batch

        return collect_and_tick

    def score(policy) -> float:
        value = evaluate(policy)
        tick()
        return value

    out = {}
    for method in methods:
        initial = GibbsPolicy(features, initial_theta, tau=1.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            result = srpi(
                features,
                gamma,
                counted(make_collect()),
                n_iterations,
                nu=METHOD_NU[method],
                nus=nus,
                n_folds=n_folds,
                rule="gibbs",
                tau=tau,
                initial_policy=initial,
                rng=np.random.default_rng([seed, 1]),
            )
        out[method] = {
            "returns": [score(initial)] + [score(p) for p in result.policies],
            "nus": result.nus,
            "theta": result.theta.tolist(),
            "tau": result.policy.tau,
        }
    return out


def summarize_curves(methods, trials: list[dict], n_per_round: int) -> dict:
    """``returns``/``returns_se`` method -> per round, ``nu_mean``, ``total_episodes``."""
    out: dict = {"methods": list(methods), "returns": {}, "returns_se": {}, "final": {}}
    for m in methods:
        mean, se = mean_se([t[m]["returns"] for t in trials])
        out["returns"][m], out["returns_se"][m] = mean.tolist(), se.tolist()
        out["final"][m] = float(mean[-1])
    n_points = len(out["returns"][methods[0]])
    out["total_episodes"] = [n_per_round * i for i in range(n_points)]
    if "srpi" in methods:
        nu_mean, nu_se = mean_se([t["srpi"]["nus"] for t in trials])
        out["nu_mean"], out["nu_se"] = nu_mean.tolist(), nu_se.tolist()
    return out


def curve_claims(methods, trials, label: str, improving: bool = True) -> list[dict]:
    """SRPI's final and mean-over-rounds returns against each fixed ``nu``; and whether each
    learner still improves after the middle round."""
    claims = []
    if "srpi" not in methods:
        return claims
    final = {m: [t[m]["returns"][-1] for t in trials] for m in methods}
    area = {m: [float(np.mean(t[m]["returns"][1:])) for t in trials] for m in methods}
    for other in ("nu0", "nu1"):
        if other in methods:
            claims.append(
                stats.paired(
                    final["srpi"],
                    final[other],
                    f"{label}: SRPI's final return above {LABELS[other]}'s",
                    "srpi",
                    other,
                )
            )
            claims.append(
                stats.paired(
                    area["srpi"],
                    area[other],
                    f"{label}: SRPI's mean return over the rounds above "
                    f"{LABELS[other]}'s (learns faster)",
                    "srpi",
                    other,
                )
            )
    if improving:
        for m in methods:
            curves = [t[m]["returns"] for t in trials]
            mid = len(curves[0]) // 2
            claims.append(
                stats.paired(
                    [c[-1] for c in curves],
                    [c[mid] for c in curves],
                    f"{label}: {LABELS[m]} improves after the middle round",
                    f"{m} final",
                    f"{m} middle",
                )
            )
    return claims


# ---------------------------------------------------------------- figures
def plot_returns(ax, summary_part: dict, methods, title: str, ylabel: str) -> None:
    x = np.array(summary_part["total_episodes"])
    for m in methods:
        stats.errorbar(
            ax, x, summary_part["returns"][m], summary_part["returns_se"][m], label=LABELS[m]
        )
    ax.set_xlabel("total number of episodes")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def plot_nu(ax, summary_part: dict, title: str) -> None:
    x = np.array(summary_part["total_episodes"][1:])
    stats.errorbar(ax, x, summary_part["nu_mean"], summary_part["nu_se"], color="C2")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("total number of episodes")
    ax.set_ylabel("flattening parameter nu (mean)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
