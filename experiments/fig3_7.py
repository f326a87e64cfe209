"""Figure 3.7: fraction of successful trials vs the number of kernels, GGK vs OGK (§3.3.1).

The two-joint arm among obstacles (:class:`statrl_drake.drake.arm.TwoJointArm`, collision
tables from Drake's SceneGraphCollisionChecker); protocol in
:class:`statrl_drake.experiments._ch3.ArmConfig`: per run, 50 series of 1,000 random moves,
the MDP-induced graph, centres at the goal states first and then at random nodes (nested:
the ``k`` kernels are the first ``k`` of one draw), Bellman-residual LSPI, and the fraction
of start states from which the greedy policy reaches the object. ``summary["success_rate"]``
maps each method to the mean over runs per kernel count in ``n_kernels``. The book: GGK far
above OGK, which never exceeds about 0.6; both dip near ``k = 20``.

Measured (``statrl run fig3_7``, the book's 30 runs): GGK above OGK at every kernel count
(p <= 0.0013), but both stay low. Mean success is GGK 0.24-0.43 and OGK 0.05-0.22 over
k = 5..40 (GGK 0.39, OGK 0.12 at 16 kernels). From the start ``A`` GGK reaches the object
in 3-27 % of the runs, OGK in none. Per run and k, GGK's success ranges from 0.02 to
0.93 and OGK's from 0.04 to 0.41.

Why, measured on stored runs 1-3 (their seeds; the stored rates are reproduced exactly;
about 2 CPU s a fit):

- the arm is larger than the book's: 2,078 states and 22 goal states, against the book's
  1,605 and 16. So for k <= 20 every kernel sits on a goal and some goals have none. From
  the exact ``V*``, the object is a median of 24 moves away (90 %: 49, at most 60; 55 from
  ``A``, where ``V*`` is 0.9^54 = 0.003).
- refused moves are not the cause. Restricting run 1's greedy choice to moves that are not
  refused changes GGK's success only from 0.089 to 0.089, 0.277 to 0.278, 0.084 to 0.085
  and 0.596 to 0.621 at k = 10, 16, 20, 40. The starts that were stuck against the
  obstacle loop instead. OGK gains more (0.079 to 0.102 at k = 16), since its greedy
  policy picks a refused move in 3.5-5.6 % of the states, GGK's in 1 %.
- nor is LSPI's fit from samples: the basis is the limit. The least-squares projection of
  ``Q*`` itself onto the same k kernels gives a greedy success of only 0.29, 0.33, 0.39
  and 0.39 at k = 10, 16, 20, 40 (GGK, run 1). Failures are not only far from the object:
  at k = 16, run 1's LSPI policy succeeds from 63 % of the states 1-9 moves away, 55 % at
  10-19, 19 % at 20-29 and none beyond 30.
- the kernel width, which the book does not give (ours: 20 grid steps), matters as much as
  the method. GGK's success at k = 10 / 20 / 40:

  ===  ==================  ==================  ==================
  run  sigma 5             sigma 10            sigma 20
  ===  ==================  ==================  ==================
  1    - / 0.26 / -        - / 0.45 / -        0.09 / 0.08 / 0.60
  2    0.00 / 0.00 / 0.09  0.69 / 0.91 / 0.75  0.88 / 0.68 / 0.45
  3    0.05 / 0.05 / 0.05  0.53 / 0.66 / 0.68  0.20 / 0.41 / 0.28
  ===  ==================  ==================  ==================

  OGK at sigma 5 reaches 0.35-0.65 in runs 1-3, more than GGK at that width and about the
  book's 0.6. At sigma 20 it reaches 0.04-0.35. At sigma 10, GGK does better than at sigma 20
  in 6 of the 7 comparisons.

So the low absolute rates come from the kernel basis (too few kernels for 22 goals and
2,078 states, at an unreported width) rather than from LSPI or the task's refused moves.
At sigma 10 GGK's success is 0.45-0.91. Whether GGK then stays above OGK by the
book's margin at every k would need the full 30 runs at that width (about 32 CPU s a run).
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
    return _ch3.plot_kernel_curves(
        summary, "success_rate", "fraction of successful trials",
        f"Two-joint arm, {len(trials)} runs (mean +- s.e.)",
        pathlib.Path(out_dir) / f"{NAME}.png", ylim=(-0.02, 1.02),
    )  # fmt: skip
