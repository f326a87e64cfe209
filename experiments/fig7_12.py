"""Figure 7.12: strokes on new shapes, not seen in training (§7.4.3).

Policies are trained as in Figure 7.9, one per style, on the 80 library shapes; each then
draws every shape of :func:`statrl_drake.sumie.shapes.new_shapes` (long S curves, hooks,
double swells, asymmetric widths, C arcs, none with the library's three-part structure)
from its start point to its end point with the mean action, the test session of §7.4.2.4.

The book: the strokes are smooth and natural on unlearned shapes. The summary measures it:
per style the fraction of shapes drawn to the end point, the fraction of moves blocked,
the mean reward per move, and the mean return of the first 32 moves against the limit.

Full run: ``statrl run fig7_12`` (1 trial). Measured with the first trial's policies of
Figure 7.9 (``--set params=...``), graded reward: in both styles all 8 shapes drawn to the
end point, no blocked move; mean reward per move 0.877 (upright) and 0.893 (oblique),
return of the first 32 moves 23.97 and 24.34 (limit 27.50). With the capped reading an
earlier run gave reward 1 at every move.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass, field

import numpy as np
from statrl_drake.experiments import _sumie, stats

from statrl_drake.sumie import env as E
from statrl_drake.sumie import render as R
from statrl_drake.sumie import shapes as S

NAME = "fig7_12"
REPRODUCES = "Figure 7.12: strokes drawn by the learned brush on new shapes"


@dataclass
class Config(_sumie.TrainedBrush):
    """Settings of Figure 7.12 (defaults: the full run)."""

    n_trials: int = 1
    styles: list = field(default_factory=lambda: ["upright", "oblique"])
    n_shapes: int = 8
    """New shapes drawn."""
    shape_seed: int = 12345
    """Seed of the new shapes' parameters."""
    max_moves: int = 300

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_shapes=2,
            max_moves=20,
            n_iterations=2,
            n_episodes=10,
            horizon=6,
            n_train_shapes=4,
        )


def run_trial(config: Config, seed: int, progress=None) -> dict:
    shapes = S.new_shapes(config.n_shapes, config.shape_seed)
    out = {}
    for n, style in enumerate(config.styles):
        policy, _ = _sumie.trained(config, style, seed + n)
        strokes = E.draw(shapes, policy, style, max_steps=config.max_moves, reward=config.reward)
        out[style] = {
            "params": policy.params.tolist(),
            "strokes": [
                {
                    "centres": s.centres.tolist(),
                    "radii": s.radii.tolist(),
                    "tips": s.tips.tolist(),
                    "rewards": s.rewards.tolist(),
                    "blocked": s.blocked.tolist(),
                    "finished": s.finished,
                }
                for s in strokes
            ],
        }
        if progress is not None:
            progress(n + 1, len(config.styles))
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    t = trials[0]
    limit = float(np.sum(config.gamma ** np.arange(32)))
    out = {"upper_limit_32_moves": limit, "styles": {}}
    for style in config.styles:
        strokes = t[style]["strokes"]
        rewards = [np.array(s["rewards"]) for s in strokes]
        first = [r[:32] @ (config.gamma ** np.arange(min(32, r.size))) for r in rewards]
        out["styles"][style] = {
            "finished_fraction": float(np.mean([s["finished"] for s in strokes])),
            "blocked_fraction": float(np.mean(np.concatenate([s["blocked"] for s in strokes]))),
            "mean_reward_per_move": float(np.mean(np.concatenate(rewards))),
            "return_first_32_moves": float(np.mean(first)),
            "params": t[style]["params"],
        }
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    shapes = S.new_shapes(config.n_shapes, config.shape_seed)
    t = trials[0]
    fig, axes = plt.subplots(
        len(config.styles),
        len(shapes),
        figsize=(2.2 * len(shapes), 2.5 * len(config.styles)),
        squeeze=False,
    )
    for row, style in enumerate(config.styles):
        for col, (shape, s) in enumerate(zip(shapes, t[style]["strokes"], strict=True)):
            img = R.stroke_picture(
                shape,
                np.array(s["centres"]),
                np.array(s["radii"]),
                np.array(s["tips"]),
                seed=col,
                brush_style=style,
            )
            ax = axes[row, col]
            ax.imshow(img)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{style}, {shape.meta['family']}", fontsize=8)
    fig.suptitle("Figure 7.12: the learned brush on shapes not seen in training")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    path = pathlib.Path(out_dir) / "fig7_12.png"
    stats.save_figure(fig, path, dpi=130, tight=False)
    return [path]
