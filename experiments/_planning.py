"""Shared parts of the planning experiments (planning_chain, planning_reach).

Each trial gives every method one number: the mean discounted return of its real test
episodes. Planner methods are named ``<planner>_<model>``: ``cem`` or ``mppi``, on
``lscde``, ``gp`` (the learned models, fitted once per trial to the same real budget
M-PGPE uses) or ``exact`` (the task's own dynamics: the oracle). This module builds the
planners, runs receding-horizon test episodes, and summarises and plots the numbers.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats

PLANNERS = ("cem", "mppi")
MODELS = ("lscde", "gp", "exact")
LABELS = {
    "m_pgpe_lscde": "M-PGPE (LSCDE)",
    "m_pgpe_gp": "M-PGPE (GP)",
    "iw_pgpe": "IW-PGPE",
    "random": "random actions",
    **{f"{p}_{m}": f"{p.upper()}-MPC ({m.upper() if m != 'exact' else 'exact model'})"
       for p in PLANNERS for m in MODELS},
}  # fmt: skip


@dataclass
class PlannerFields:
    """The CEM and MPPI settings of the planning experiments' Configs (which subclass it,
    and may give ``temperature`` another default)."""

    elite_fraction: float = 0.1
    """CEM: the fraction of the population kept as elites."""
    init_std: float = 0.5
    """CEM: the initial standard deviation, as a fraction of the box's half-width."""
    temperature: float = 0.3
    """MPPI: the temperature, in units of the return."""
    noise_std: float = 0.3
    """MPPI: the perturbation standard deviation, as a fraction of the box's half-width."""


@dataclass
class ModelPlannerFields(PlannerFields):
    """:class:`PlannerFields` and where the planners simulate their models."""

    plan_path: str = "numpy"
    """Where the planners simulate a learned or exact model: ``"numpy"``
    (:class:`~statrl_drake.planning.ModelEnvReturns`) or ``"drake"`` (the model as the
    stochastic Drake plant, :class:`~statrl_drake.planning.DrakePlantReturns`); the same
    seed gives the same plans on both."""


def split(method: str) -> tuple[str, str] | None:
    """``("cem", "lscde")`` for ``"cem_lscde"``; ``None`` for a method that is not a planner."""
    head, _, tail = method.partition("_")
    return (head, tail) if head in PLANNERS and tail in MODELS else None


def check_config(config, known) -> None:
    """A planning experiment's ``plan_path`` and ``methods`` (``known``: its non-planner ones)."""
    if config.plan_path not in ("numpy", "drake"):
        raise ValueError(f"plan_path must be 'numpy' or 'drake', got {config.plan_path!r}")
    check_methods(config.methods, known)


def check_methods(methods, known) -> None:
    bad = [m for m in methods if m not in known and split(m) is None]
    if bad:
        raise ValueError(f"unknown methods {bad}; known: {sorted(known)} and <cem|mppi>_<model>")


def make_planner(kind: str, config, low, high, population=None, iterations=None):
    from statrl_drake.planning import CEMPlanner, MPPIPlanner

    common = dict(
        horizon=config.plan_horizon,
        population=config.population if population is None else population,
        iterations=config.plan_iterations if iterations is None else iterations,
        n_samples=config.n_samples,
        gamma=config.gamma,
    )
    if kind == "cem":
        elites = max(1, round(config.elite_fraction * common["population"]))
        return CEMPlanner(low, high, elites=elites, init_std=config.init_std, **common)
    return MPPIPlanner(
        low, high, temperature=config.temperature, noise_std=config.noise_std, **common
    )


def open_loop(model_env, config, period: float = 1.0):
    """``model_env`` simulated where ``config.plan_path`` says: numpy or the Drake plant."""
    from statrl_drake.planning import DrakePlantReturns, ModelEnvReturns

    if config.plan_path == "drake":
        return DrakePlantReturns(model_env, period)
    return ModelEnvReturns(model_env)


def plan_test(env, planner, model_env, n_episodes: int, horizon: int, gamma: float, rng,
              **rollout_kw) -> dict:  # fmt: skip
    """Receding-horizon test episodes on the real ``env``: their mean discounted return,
    the planning seconds per decision of one episode (a batched env plans all its episodes
    in one call; the time is divided by the start states planned for) and the model's own
    mean estimate of the plans' returns (over the planning horizon only, so below an
    episode's return when the horizon is shorter)."""
    from statrl_drake.planning import RecedingHorizonPolicy

    policy = RecedingHorizonPolicy(planner, model_env)
    episodes = env.rollout(policy, n_episodes, horizon, rng, **rollout_kw)
    s = policy.stats
    return {
        "return": float(np.mean(episodes.returns(gamma))),
        "seconds_per_decision": s.seconds / s.plans,
        "model_return": float(np.mean(s.expected_returns)),
    }


def summarize(rows: dict[str, list[dict]], claims) -> dict:
    """``rows[key]`` is the per-trial list of ``{"return", ...}`` of one method (key: the
    method, or ``variant/method``). The summary keys of the planning experiments, and the
    claims ``(a, b, text)`` tested with one-sided paired t-tests."""
    out: dict = {"methods": list(rows), "returns": {}, "final_mean": {}, "final_se": {},
                 "seconds_per_decision": {}, "model_return": {}}  # fmt: skip
    for key, trials in rows.items():
        r = [t["return"] for t in trials]
        out["returns"][key] = r
        out["final_mean"][key], out["final_se"][key] = stats.mean_se(r)
        if all("seconds_per_decision" in t for t in trials):
            out["seconds_per_decision"][key] = float(
                np.mean([t["seconds_per_decision"] for t in trials])
            )
        if all("model_return" in t for t in trials):
            out["model_return"][key] = float(np.mean([t["model_return"] for t in trials]))
    out["n_trials"] = len(next(iter(rows.values()))) if rows else 0
    out["claims"] = [
        stats.paired(out["returns"][a], out["returns"][b], text, a, b)
        for a, b, text in claims
        if a in rows and b in rows
    ]
    return out


def plot(summary: dict, groups: dict[str, list[str]], title: str, path: pathlib.Path) -> list:
    """Bars of the final mean real return (± s.e.) of every method, one panel per group."""
    width = 4.2 * len(groups) + 1
    fig, axes = stats.pyplot().subplots(1, len(groups), figsize=(width, 4.4), squeeze=False)
    for ax, (name, keys) in zip(axes[0], groups.items(), strict=True):
        keys = [k for k in keys if k in summary["final_mean"]]
        labels = [LABELS[k.split("/")[-1]] for k in keys]
        mean = [summary["final_mean"][k] for k in keys]
        se = [summary["final_se"][k] for k in keys]
        shade = {"lscde": "C0", "gp": "C1", "exact": "C2"}
        colours = [shade.get(k.rsplit("_", 1)[-1], "C7") for k in keys]
        ax.barh(range(len(keys)), mean, xerr=se, color=colours, capsize=3)
        ax.set_yticks(range(len(keys)), labels, fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("real return (mean ± s.e. over runs)")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3, axis="x")
    fig.suptitle(title, fontsize=10)
    return [stats.save_figure(fig, path)]
