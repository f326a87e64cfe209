"""Figure 7.11: strokes drawn by RL over its updates and by DP over candidate counts (§7.4.3).

One policy is trained as in Figure 7.9 (upright style); the policy after each update in
``snapshots`` draws the shapes (left columns), and DP
(:func:`statrl_drake.sumie.dp.dp_stroke`) draws them with each number of footprint
candidates in ``candidates`` (right columns; the book stacks them as rows). Shapes:
library shapes with a curve and a taper. Each stroke is drawn until the end point or
``max_moves`` moves (RL: also until blocked three times in a row), scored by its
discounted return over all its moves, and rendered with
:func:`statrl_drake.sumie.render.stroke_picture`.
The RL strokes sample their actions from the policy (``greedy = False``, one seeded
generator per snapshot), as in training: the mean action of the initial policy,
``theta = 0``, is already "follow the axis", so greedy strokes would not show what
learning changes (the deviation shrinking from 2 rad and the mean's feedback on ``d``).

The book: RL's strokes are smooth with stable poses after the 30th update; DP with 5, 60
and 100 candidates is poor. The summary lists the return of every stroke. These returns sum
over a whole stroke, so a stroke that takes more (shorter) moves scores more: compare them
within a column type, and see Figure 7.10 for the fixed-length comparison. Measured (1
trial, graded reward, the default): RL after 1, 5, 10, 30, 50 updates 5.2, 15.7, 22.7,
31.9, 30.6 (first shape) and 5.6, 15.5, 22.0, 35.2, 34.4 (second); DP 25.3, 30.3, 30.8,
31.2 (first) and 28.4, 33.3, 33.8, 34.3 (second) with 5, 60, 100, 180 candidates, 0.09 s,
4.7 s, 21 s and ~100 s per stroke (load average ~23). DP's 5-candidate stroke on the first
shape visibly leaves the axis and skips part of the shape; from 60 candidates on its
strokes look like RL's after 30 updates. With the capped reading an earlier run gave DP
33.1 and 36.4 at every candidate count.

Full run: ``statrl run fig7_11`` (1 trial).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass, field

import numpy as np
from statrl_drake.experiments import _sumie, stats

from statrl_drake.sumie import brush as B
from statrl_drake.sumie import dp as DP
from statrl_drake.sumie import env as E
from statrl_drake.sumie import render as R
from statrl_drake.sumie import shapes as S

NAME = "fig7_11"
REPRODUCES = "Figure 7.11: strokes by RL after several updates and by DP with several candidates"


@dataclass
class Config(_sumie.TrainedBrush):
    """Settings of Figure 7.11 (defaults: the full run)."""

    n_trials: int = 1
    style: str = "upright"
    shape_indices: list = field(default_factory=lambda: [21, 46])
    """Library shapes drawn (a flicked and a curved tail)."""
    snapshots: list = field(default_factory=lambda: [1, 5, 10, 30, 50])
    """Updates after which the RL policy draws (0: the initial policy)."""
    candidates: list = field(default_factory=lambda: [5, 60, 100, 180])
    """DP footprint candidates per step."""
    max_moves: int = 60
    """Moves at most per stroke (RL and DP; enough to reach the end of these shapes)."""
    greedy: bool = False
    """RL strokes with the mean action instead of sampled ones."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            snapshots=[0, 2],
            candidates=[5, 9],
            max_moves=8,
            n_iterations=2,
            n_episodes=10,
            horizon=6,
            n_train_shapes=4,
            shape_indices=[21],
        )


def _stroke(s) -> dict:
    return {"centres": s.centres.tolist(), "radii": s.radii.tolist(), "tips": s.tips.tolist()}


def run_trial(config: Config, seed: int, progress=None) -> dict:
    lib = S.training_library(n=max(config.shape_indices) + 1)
    shapes = [lib[i] for i in config.shape_indices]
    bank = B.ShapeBank.of(shapes)
    total = 1 + len(config.candidates)
    _, result = _sumie.trained(config, config.style, seed)
    if progress is not None:
        progress(1, total)
    params = (
        result.params
        if result is not None
        else np.array([config.params[config.style]] * (max(config.snapshots) + 1))
    )
    rl = {}
    for k in config.snapshots:
        rng = np.random.default_rng([seed, k])
        strokes = E.draw(
            bank,
            E.policy_with(params[k]),
            config.style,
            rng=rng,
            max_steps=config.max_moves,
            greedy=config.greedy,
            reward=config.reward,
        )
        rl[str(k)] = [{**_stroke(s), "return": s.discounted_return(config.gamma)} for s in strokes]
    dp = {}
    for n, m in enumerate(config.candidates):
        runs = [
            DP.dp_stroke(bank, i, config.style, m, config.max_moves, config.gamma, config.reward)
            for i in range(len(shapes))
        ]
        dp[str(m)] = [
            {
                "centres": r.centres.tolist(),
                "radii": r.radii.tolist(),
                "tips": r.tips.tolist(),
                "return": r.discounted_return(config.gamma),
                "seconds": r.seconds,
            }
            for r in runs
        ]
        if progress is not None:
            progress(n + 2, total)
    return {"rl": rl, "dp": dp}


def summarize(config: Config, trials: list[dict]) -> dict:
    t = trials[0]
    lib = S.training_library(n=max(config.shape_indices) + 1)
    return {
        "rl_returns": {k: [s["return"] for s in v] for k, v in t["rl"].items()},
        "dp_returns": {k: [s["return"] for s in v] for k, v in t["dp"].items()},
        "dp_seconds": {k: [s["seconds"] for s in v] for k, v in t["dp"].items()},
        "shapes": [lib[i].name for i in config.shape_indices],
    }


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    lib = S.training_library(n=max(config.shape_indices) + 1)
    shapes = [lib[i] for i in config.shape_indices]
    t = trials[0]
    rows = [("RL", k, t["rl"][str(k)]) for k in config.snapshots]
    rows += [("DP", m, t["dp"][str(m)]) for m in config.candidates]
    n_col = len(rows)
    fig, axes = plt.subplots(
        len(shapes), n_col, figsize=(1.9 * n_col, 2.35 * len(shapes)), squeeze=False
    )
    for col, (kind, key, strokes) in enumerate(rows):
        for row, (shape, s) in enumerate(zip(shapes, strokes, strict=True)):
            img = R.stroke_picture(
                shape, np.array(s["centres"]), np.array(s["radii"]), np.array(s["tips"]), seed=row
            )
            ax = axes[row, col]
            ax.imshow(img)
            ax.set_xticks([])
            ax.set_yticks([])
            label = f"RL, update {key}" if kind == "RL" else f"DP, {key} cand."
            ax.set_title(f"{label}\nreturn {s['return']:.2f}", fontsize=8)
    fig.suptitle("Figure 7.11: strokes by RL (after k updates) and by DP (M candidates)")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    path = pathlib.Path(out_dir) / "fig7_11.png"
    stats.save_figure(fig, path, dpi=130, tight=False)
    return [path]
