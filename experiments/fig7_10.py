"""Figure 7.10: return and computation time of RL vs dynamic programming (§7.4.3).

RL: the policy trained as in Figure 7.9 (one training run per trial) draws each evaluation
shape from its start point with its mean action, ``T = 32`` moves. DP
(:func:`statrl_drake.sumie.dp.dp_stroke`, after Xie et al. 2011): the best 32-move stroke
over ``M`` footprint candidates per step, for each ``M`` of ``candidates``. Both are scored
by the same exact reward, the discounted return of their 32 moves (upper limit 27.50).
Times: DP's search per stroke; RL's drawing per stroke (applying the learned policy, what
replaces the search once trained); RL's training time is reported beside it. Also
reported: the return of the initial policy's mean action (``theta = 0``: turn by 0
relative to the axis, i.e. follow it), a reference for how much the reward leaves to
learn for a deterministic stroke.

Evaluation shapes: the first ``n_shapes`` of :func:`statrl_drake.sumie.shapes.new_shapes`
(long enough for 32 moves, not in the training queue).

The book: DP's best return is 26.27 at 180 candidates, RL's 26.44, and RL is about 50 times
faster. The summary gives both returns, the DP time at every ``M``, and the DP/RL time
ratio at every ``M`` (``speedup``) and at DP's best ``M`` (ties: the smallest).

Full run: ``statrl run fig7_10`` (1 trial). Measured with the graded reward (the default,
:mod:`statrl_drake.sumie.brush`): RL 24.10 (the initial policy's mean action 23.50); DP
21.91, 23.91, 24.19, 24.71, 25.13, 25.58, 25.82, 25.96, 26.10 at 5, 10, 20, 40, 60, 100,
140, 180, 240 candidates, so DP improves steadily with its candidates and passes RL from
20 on (the book: RL 26.44 above DP's best 26.27 at 180). DP per stroke 0.12 s (5), 5.2 s
(60), 19 s (100), 139 s (180), 166 s (240) against RL's drawing 0.11 s: 47x at 60 and
~1,300x at 180 candidates (the book: ~50x at 180; our DP runs over pairs of candidates,
``M^3`` per step); RL's training took 125 s (load average ~23). With the capped reading
(``--set reward=capped``) an earlier run gave 27.50 for RL, for the initial policy and
for DP at every ``M``: any stroke that keeps near the axis without being blocked earns the
limit there.

Why RL ends below DP here (the book: RL 26.44 above DP's best 26.27), measured by short
diagnostic runs on the three evaluation shapes (96 moves). REINFORCE was trained as in a
trial, seed 0 (15 CPU s; greedy return 24.19), and DP run at 5-60 candidates (at most 1.2
CPU s a stroke). Mean per move:

=======  ======  =====  =========  =======  =========  =======
stroke   reward  E_loc  E_posture  Delta w  Delta phi  Delta d
=======  ======  =====  =========  =======  =========  =======
initial  0.855   0.023  0.349      0.576    0.347      0.124
RL       0.879   0.086  0.213      0.491    0.108      0.038
DP, 20   0.881   0.062  0.236      0.564    0.100      0.043
DP, 40   0.899   0.096  0.145      0.290    0.073      0.072
DP, 60   0.915   0.083  0.117      0.213    0.080      0.057
=======  ======  =====  =========  =======  =========  =======

No move of any of them is blocked or lands on covered paper. What DP gains over RL is in
``Delta omega``, the change of the direction of motion: (0.491 - 0.213) / 3 = 0.093 of the
0.096 gap in ``E_posture``. ``Delta x`` is a relative change,
``(x_t - x_{t-1})^2 / (|x_t| + |x_{t-1}|)^2``, and 1 when x stays exactly 0. A tiny
direction that flips sign costs as much as a large one. Once its candidates are dense
enough (40 and up), DP finds paths whose direction changes far less from move to move.

RL cannot, and that is not training length. Its greedy return after 25, 50, 100, 150 and
200 updates is 24.12, 24.19, 24.02, 23.94 and 24.46 (46 CPU s). It is the policy. A direct
search (Powell, 250-390 evaluations) over the six mean weights of the deterministic linear
policy, scored on these three shapes themselves, finds at best 24.79 (from RL's 200-update
weights) and 24.52 (from zero). Both are below DP's 25.13 at 60 candidates. Powell is a
local search, so this shows only that no mean linear in ``(omega, phi, d, kappa1, kappa2,
l)`` near these weights draws strokes like DP's.

How the book's RL got to 26.44 (96 % of the limit) is not recoverable from the text. Its
printed reward is an unbounded quotient, and the graded reading is ours. With the capped
reading every method earns the limit. Rerunning DP at 180 and 240 candidates (139-166 s a
stroke, 3 strokes each) would only repeat the numbers above.
"""

from __future__ import annotations

import dataclasses
import pathlib
import time
from dataclasses import dataclass, field

import numpy as np
from statrl_drake.experiments import stats

from statrl_drake.sumie import brush as B
from statrl_drake.sumie import dp as DP
from statrl_drake.sumie import env as E
from statrl_drake.sumie import shapes as S

NAME = "fig7_10"
REPRODUCES = "Figure 7.10: return and computation time of RL and DP vs footprint candidates"
BOOK = {"dp_best": 26.27, "dp_best_candidates": 180, "rl": 26.44, "speedup": 50.0}


@dataclass
class Config:
    """Settings of Figure 7.10 (defaults: the full run)."""

    n_trials: int = 1
    """Training runs (each evaluated on the same shapes)."""
    style: str = "upright"
    """Brush style of the comparison."""
    candidates: list = field(default_factory=lambda: [5, 10, 20, 40, 60, 100, 140, 180, 240])
    """Numbers M of DP footprint candidates per step."""
    n_shapes: int = 3
    """Evaluation shapes."""
    n_moves: int = 32
    """Moves per stroke T."""
    gamma: float = 0.99
    n_iterations: int = 50
    """REINFORCE updates of the RL policy (as Figure 7.9)."""
    n_episodes: int = 300
    learning_rate: float = 0.1
    n_train_shapes: int = 80
    reward: str = "graded"
    """Reading of the brush reward: ``"graded"`` or ``"capped"`` (:mod:`.sumie.brush`)."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            candidates=[5, 10],
            n_shapes=1,
            n_moves=6,
            n_iterations=2,
            n_episodes=10,
            n_train_shapes=4,
        )


def eval_shapes(config: Config) -> list:
    return S.new_shapes(max(config.n_shapes, 1))[: config.n_shapes]


def run_trial(config: Config, seed: int, progress=None) -> dict:
    total = 1 + len(config.candidates)
    t0 = time.perf_counter()
    result = E.train(
        S.training_library(n=config.n_train_shapes),
        config.style,
        n_iterations=config.n_iterations,
        n_episodes=config.n_episodes,
        horizon=config.n_moves,
        gamma=config.gamma,
        learning_rate=config.learning_rate,
        rng=np.random.default_rng(seed),
        reward=config.reward,
    )
    train_seconds = time.perf_counter() - t0
    if progress is not None:
        progress(1, total)
    shapes = eval_shapes(config)
    policy = E.policy_with(result.final_params)
    bank = B.ShapeBank.of(shapes)
    t0 = time.perf_counter()
    strokes = E.draw(bank, policy, config.style, max_steps=config.n_moves, reward=config.reward)
    rl_seconds = (time.perf_counter() - t0) / len(shapes)
    initial = E.draw(
        bank, E.initial_policy(), config.style, max_steps=config.n_moves, reward=config.reward
    )
    rl = {
        "return": float(np.mean([s.discounted_return(config.gamma) for s in strokes])),
        "initial_policy_return": float(
            np.mean([s.discounted_return(config.gamma) for s in initial])
        ),
        "seconds": rl_seconds,
        "train_seconds": train_seconds,
        "final_params": result.final_params.tolist(),
    }
    dp = {}
    for n, m in enumerate(config.candidates):
        res = [
            DP.dp_stroke(bank, k, config.style, m, config.n_moves, config.gamma, config.reward)
            for k in range(len(shapes))
        ]
        dp[str(m)] = {
            "return": float(np.mean([r.discounted_return(config.gamma) for r in res])),
            "seconds": float(np.mean([r.seconds for r in res])),
        }
        if progress is not None:
            progress(n + 2, total)
    return {"rl": rl, "dp": dp}


def summarize(config: Config, trials: list[dict]) -> dict:
    keys = [str(m) for m in config.candidates]
    dp = {
        m: {
            "return": float(np.mean([t["dp"][m]["return"] for t in trials])),
            "seconds": float(np.mean([t["dp"][m]["seconds"] for t in trials])),
        }
        for m in keys
    }
    names = ("return", "seconds", "train_seconds", "initial_policy_return")
    rl = {
        name: float(np.mean([t["rl"][name] for t in trials if name in t["rl"]]))
        for name in names
        if any(name in t["rl"] for t in trials)
    }
    best = max(keys, key=lambda m: (dp[m]["return"], -int(m)))
    limit = float(np.sum(config.gamma ** np.arange(config.n_moves)))
    return {
        "rl": rl,
        "dp": dp,
        "upper_limit": limit,
        "dp_best": {"candidates": int(best), **dp[best]},
        "speedup_at_dp_best": dp[best]["seconds"] / max(rl["seconds"], 1e-12),
        "speedup": {m: dp[m]["seconds"] / max(rl["seconds"], 1e-12) for m in keys},
        "dp_time_growth": dp[keys[-1]]["seconds"] / max(dp[keys[0]]["seconds"], 1e-12),
        "claim": {
            "book": BOOK,
            "rl_at_least_dp_best": bool(rl["return"] >= dp[best]["return"] - 1e-9),
            "rl_faster": bool(dp[best]["seconds"] > rl["seconds"]),
        },
        "n_trials": len(trials),
    }


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    m = np.array(config.candidates)
    ret = np.array([summary["dp"][str(k)]["return"] for k in m])
    sec = np.array([summary["dp"][str(k)]["seconds"] for k in m])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.plot(m, ret, "o-", label="DP")
    a1.axhline(summary["rl"]["return"], color="C3", label="RL")
    a1.axhline(summary["upper_limit"], color="k", ls="--", lw=1, label="upper limit")
    a1.set_xlabel("footprint candidates per step")
    a1.set_ylabel("return")
    a1.set_title("(a) return")
    a1.legend(loc="lower right")
    a1.grid(alpha=0.3)
    a2.semilogy(m, sec, "o-", label="DP search")
    a2.axhline(summary["rl"]["seconds"], color="C3", label="RL drawing")
    a2.set_xlabel("footprint candidates per step")
    a2.set_ylabel("seconds per stroke")
    a2.set_title("(b) computation time")
    a2.legend()
    a2.grid(alpha=0.3, which="both")
    shapes = f"{config.n_shapes} shape" + ("s" if config.n_shapes != 1 else "")
    fig.suptitle(f"Figure 7.10: RL vs DP, {config.style} style, mean over {shapes}")
    path = pathlib.Path(out_dir) / "fig7_10.png"
    stats.save_figure(fig, path)
    return [path]
