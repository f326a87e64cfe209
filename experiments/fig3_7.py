"""Figure 3.7: fraction of successful trials vs the number of kernels, GGK vs OGK (§3.3.1).

The two-joint arm among obstacles (:class:`statrl_drake.drake.arm.TwoJointArm`, collision
tables from Drake's SceneGraphCollisionChecker); protocol in
:class:`statrl_drake.experiments._ch3.ArmConfig`: per run, 50 series of 1,000 random moves,
the MDP-induced graph, centres at the goal states first and then at random nodes (nested:
the ``k`` kernels are the first ``k`` of one draw), Bellman-residual LSPI, and the fraction
of start states from which the greedy policy reaches the object. ``summary["success_rate"]``
maps each method to the mean over runs per kernel count in ``n_kernels``. The book: GGK far
above OGK, which never exceeds about 0.6; both dip near ``k = 20``.
"""

from __future__ import annotations

import pathlib

import numpy as np
from statrl_drake.experiments import _ch3, stats

NAME = "fig3_7"
REPRODUCES = "Figure 3.7: robot-arm success rate vs number of kernels, GGK vs OGK (Drake)"

Config = _ch3.ArmConfig


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _ch3.arm_trial(config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    rates = {m: np.array([t["success_rate"][m] for t in trials]) for m in config.methods}
    out = {
        "n_kernels": list(config.n_kernels),
        "methods": list(config.methods),
        "n_runs": len(trials),
        "success_rate": {m: r.mean(axis=0).tolist() for m, r in rates.items()},
        "success_rate_se": {
            m: stats.mean_se(r)[1].tolist() if len(r) > 1 else None for m, r in rates.items()
        },
        "reaches_from_A": {
            m: np.mean([t["reaches_from_start"][m] for t in trials], axis=0).tolist()
            for m in config.methods
        },
        "n_states": trials[0]["n_states"],
        "n_goals": trials[0]["n_goals"],
        "n_nodes_mean": float(np.mean([t["n_nodes"] for t in trials])),
        "book": {"n_nodes": 1605, "n_goals": 16, "ogk_max_success": 0.6},
    }
    if "ggk" in rates and "ogk" in rates:
        out["claims"] = [
            stats.paired(
                rates["ggk"][:, i], rates["ogk"][:, i],
                f"GGK succeeds more often than OGK with {k} kernels", "ggk", "ogk",
            )
            for i, k in enumerate(config.n_kernels)
        ]  # fmt: skip
        out["ogk_max_success"] = float(max(out["success_rate"]["ogk"]))
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    k = summary["n_kernels"]
    for method, style in (("ggk", "o-"), ("ogk", "s--")):
        if method not in summary["success_rate"]:
            continue
        mean = np.asarray(summary["success_rate"][method])
        se = summary["success_rate_se"][method]
        ax.plot(k, mean, style, label=_ch3.METHOD_LABELS[method])
        if se is not None:
            ax.fill_between(k, mean - np.asarray(se), mean + np.asarray(se), alpha=0.2)
    ax.set_xlabel("number of kernels")
    ax.set_ylabel("fraction of successful trials")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(f"Two-joint arm, {len(trials)} runs (mean +- s.e.)", fontsize=10)
    return _ch3.save(fig, pathlib.Path(out_dir) / f"{NAME}.png")
