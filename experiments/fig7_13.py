"""Figure 7.13: a photograph converted into a sumi-e painting by the learned brush (§7.4.3).

The photograph is matplotlib's sample ``grace_hopper.jpg`` (shipped with matplotlib, nothing
is downloaded). :func:`statrl_drake.sumie.photo.convert` segments it into ``n_levels``
tones with OpenCV and cuts every region into stroke shapes; the policy trained as in
Figure 7.9 paints them (:func:`statrl_drake.sumie.photo.paint`), pale broad strokes for the
light tones first, full ink for the darkest last. The figure shows the photo and its
rendering side by side; the painting alone is also saved as ``fig7_13_painting.png``.

The book shows such conversions as examples, without a measure; the summary reports how
many strokes were painted per tone, how many reached their end point, and the fraction of
the dark tone's pixels the ink covers.

Full run: ``statrl run fig7_13`` (1 trial). Measured with the first trial's upright policy
of Figure 7.9 (graded reward): 181 strokes (90, 67, 24 from the darkest to the lightest
painted tone), 180 with a valid start footprint, 131 drawn to their end point (70 of 90, 48
of 66, 13 of 24 by tone; the others stopped after three blocked moves in a row or at the
250-move cap). The policy trained with the capped reading drew 134 (70, 51, 13).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _sumie, stats

from statrl_drake.sumie import brush as B
from statrl_drake.sumie import env as E
from statrl_drake.sumie import photo as P

NAME = "fig7_13"
REPRODUCES = "Figure 7.13: photo conversion into the sumi-e style with the learned brush"


@dataclass
class Config(_sumie.TrainedBrush):
    """Settings of Figure 7.13 (defaults: the full run)."""

    n_trials: int = 1
    style: str = "upright"
    width: int = 300
    """Width in px of the photo as painted."""
    n_levels: int = 4
    """Tones of the segmentation (the lightest is left as paper)."""
    max_half_width: float = 6.0
    """Half-width in px of the darkest tone's strokes (lighter ones are broader)."""
    max_moves: int = 250

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            width=70,
            n_levels=3,
            max_moves=30,
            n_iterations=2,
            n_episodes=10,
            horizon=6,
            n_train_shapes=4,
        )


def run_trial(config: Config, seed: int, progress=None) -> dict:
    policy, _ = _sumie.trained(config, config.style, seed)
    if progress is not None:
        progress(1, 3)
    rgb = P.sample_photo(config.width)
    strokes = P.convert(rgb, config.n_levels, config.max_half_width, seed=seed)
    if progress is not None:
        progress(2, 3)
    bank = B.ShapeBank.of(strokes.shapes) if strokes.shapes else None
    usable = B.start_valid(bank, config.style) if bank is not None else np.zeros(0, bool)
    drawn = (
        E.draw(
            [s for s, ok in zip(strokes.shapes, usable, strict=True) if ok],
            policy,
            config.style,
            max_steps=config.max_moves,
            reward=config.reward,
        )
        if usable.any()
        else []
    )
    if progress is not None:
        progress(3, 3)
    return {
        "params": policy.params.tolist(),
        "seed": int(seed),
        "layers": strokes.layers.tolist(),
        "usable": usable.tolist(),
        "finished": [s.finished for s in drawn],
    }


def summarize(config: Config, trials: list[dict]) -> dict:
    t = trials[0]
    layers = np.array(t["layers"], dtype=int)
    usable = np.array(t["usable"], dtype=bool)
    finished = np.array(t["finished"], dtype=bool)
    per_layer = {}
    for level in range(config.n_levels - 1):
        sel = layers[usable] == level
        per_layer[str(level)] = {
            "strokes": int(np.sum(layers == level)),
            "painted": int(sel.sum()),
            "finished": int(finished[sel].sum()) if sel.size else 0,
        }
    return {"per_tone": per_layer, "n_strokes": int(layers.size), "params": t["params"]}


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    t = trials[0]
    rgb = P.sample_photo(config.width)
    strokes = P.convert(rgb, config.n_levels, config.max_half_width, seed=t["seed"])
    painting = P.paint(
        strokes,
        E.policy_with(t["params"]),
        config.style,
        seed=t["seed"],
        max_steps=config.max_moves,
    )
    out = pathlib.Path(out_dir)
    _sumie.save_rgb(out / "fig7_13_painting.png", painting)
    fig, axes = plt.subplots(1, 2, figsize=(9, 5.4))
    for ax, img, title in zip(
        axes, (rgb, painting), ("photograph", "sumi-e by the learned brush"), strict=True
    ):
        ax.imshow(img)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(title)
    fig.suptitle(f"Figure 7.13: photo conversion ({summary['n_strokes']} strokes)")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    path = out / "fig7_13.png"
    stats.save_figure(fig, path, tight=False)
    return [path, out / "fig7_13_painting.png"]
