"""Figure 7.9: the brush agent's return over REINFORCE updates, both brush styles (§7.4.3).

Per trial and style: REINFORCE with the optimal baseline (§7.2.2) from ``theta = (0, ..., 0,
2)``, ``N = 300`` episodes of ``T = 32`` moves per update, ``gamma = 0.99``, on the queue of
the 80 generated training shapes (:func:`statrl_drake.sumie.shapes.training_library`), with
the start-footprint rule between episodes (:class:`statrl_drake.sumie.env.BrushEnv`).
Settings the book leaves open, our choices: 50 updates (the book's figure shows the rise and
plateau; it says strokes are good after the 30th), the normalised step of length 0.1.

The curve is the mean discounted return of the 300 training episodes of each update; the
upper limit is reward 1 at every move, ``sum_{t<32} 0.99^t = 27.50``. The book: returns rise
sharply early and approach the limit. The summary checks it: the final mean as a fraction
of the limit and the first update whose mean passes 90% of it.

Full run: ``statrl run fig7_9 --workers 2`` (10 trials). Measured with the graded reward
(the default, :mod:`statrl_drake.sumie.brush`): the mean return rises from 5.16 (upright)
and 5.09 (oblique) at the first update, past half the limit at updates 11 and 12 and past
80% at updates 21 and 20, then levels off at 23.4-23.9: 23.44 and 23.91 at the 50th update
(85% and 87% of the limit, sd 0.23 and 0.24 over the trials); 90% of the limit is never
reached, so the summary's verdict is false. Near the level of following the axis: a move
with ``omega = 0`` after one with ``omega = 0`` has ``Delta omega = 1`` (the book's rule for
an unchanged zero), so on a straight stretch it earns at most ``2 / (2 + 1/3) = 0.86``.
The deviation falls from 2 to 0.05 (REINFORCE's reset value when a step would make it
non-positive). About 90 s per trial and style (2 workers, load average ~23). With the
capped reading (``--set reward=capped``) the curves end at 27.50 and 27.48, i.e. at the
limit, since every move near the axis earns exactly 1 there.
"""

from __future__ import annotations

import dataclasses
import pathlib
import time
from dataclasses import dataclass, field

import numpy as np
from statrl_drake.experiments import stats

from statrl_drake.sumie import env as E
from statrl_drake.sumie import shapes as S

NAME = "fig7_9"
REPRODUCES = "Figure 7.9: return vs policy update of the sumi-e brush agent, both styles"


@dataclass
class Config:
    """Settings of Figure 7.9 (defaults: the full run)."""

    n_trials: int = 10
    """Independent training runs per style."""
    styles: list = field(default_factory=lambda: ["upright", "oblique"])
    """Brush styles, trained separately."""
    n_iterations: int = 50
    """Policy updates (not given in §7.4.3)."""
    n_episodes: int = 300
    """Episodes per update N."""
    horizon: int = 32
    """Moves per episode T."""
    gamma: float = 0.99
    """Discount."""
    learning_rate: float = 0.1
    """Length of the normalised REINFORCE step (not given in the book)."""
    sigma: float = 2.0
    """Initial standard deviation (the last entry of the book's initial theta)."""
    n_shapes: int = 80
    """Training shapes in the queue (the first n of the library)."""
    reward: str = "graded"
    """Reading of the brush reward: ``"graded"`` or ``"capped"`` (:mod:`.sumie.brush`)."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self, n_trials=2, n_iterations=3, n_episodes=20, horizon=8, n_shapes=8
        )


def upper_limit(config: Config) -> float:
    """Return of reward 1 at every move."""
    return float(np.sum(config.gamma ** np.arange(config.horizon)))


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Train each style from its own random stream; returns the learning curves."""
    shapes = S.training_library(n=config.n_shapes)
    streams = np.random.SeedSequence(seed).spawn(len(config.styles))
    out = {}
    total = config.n_iterations * len(config.styles)
    for n, (style, stream) in enumerate(zip(config.styles, streams, strict=True)):

        def report(step, n=n):
            if progress is not None:
                progress(n * config.n_iterations + step.iteration + 1, total)

        start = time.perf_counter()
        result = E.train(
            shapes,
            style,
            n_iterations=config.n_iterations,
            n_episodes=config.n_episodes,
            horizon=config.horizon,
            gamma=config.gamma,
            learning_rate=config.learning_rate,
            sigma=config.sigma,
            rng=np.random.default_rng(stream),
            callback=report,
            reward=config.reward,
        )
        out[style] = {
            "returns": result.returns.tolist(),
            "final_params": result.final_params.tolist(),
            "seconds": time.perf_counter() - start,
        }
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    limit = upper_limit(config)
    returns, sd, claims = {}, {}, {}
    for style in config.styles:
        curves = np.array([t[style]["returns"] for t in trials])
        mean = curves.mean(axis=0)
        returns[style] = mean.tolist()
        sd[style] = curves.std(axis=0).tolist()
        passed = np.flatnonzero(mean >= 0.9 * limit)
        claims[style] = {
            "initial_mean": float(mean[0]),
            "final_mean": float(mean[-1]),
            "final_fraction_of_limit": float(mean[-1] / limit),
            "first_update_above_90pct": int(passed[0]) + 1 if passed.size else None,
            "verdict": bool(mean[-1] >= 0.9 * limit and mean[-1] > mean[0]),
            "seconds_per_trial": float(np.mean([t[style]["seconds"] for t in trials])),
        }
    return {
        "returns": returns,
        "returns_sd": sd,
        "upper_limit": limit,
        "claim": "returns rise sharply early and approach the upper limit (Figure 7.9)",
        "claims": claims,
        "n_trials": len(trials),
    }


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for style, color in zip(config.styles, ("C0", "C3"), strict=False):
        mean = np.array(summary["returns"][style])
        sd = np.array(summary["returns_sd"][style])
        it = np.arange(1, mean.size + 1)
        ax.plot(it, mean, color=color, label=f"RL, {style} style")
        ax.fill_between(it, mean - sd, mean + sd, color=color, alpha=0.2)
    ax.axhline(summary["upper_limit"], color="k", ls="--", lw=1, label="upper limit")
    ax.set_xlabel("policy update iteration")
    ax.set_ylabel("return")
    ax.set_title(f"Figure 7.9: mean and sd over {summary['n_trials']} trials")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    path = pathlib.Path(out_dir) / "fig7_9.png"
    stats.save_figure(fig, path)
    return [path]
