"""Figure 8.4: desired and actual wrist trajectories under a random policy (§8.3).

The target angles come from a random policy (the book's Gaussian policy with mean 0 and
``sigma = 0.1``) every 0.2 s; between decisions the desired trajectory is the book's
``a_t + u adot_t`` and the PD controller tracks it at 2 ms
(:class:`~statrl_drake.drake.ball_balancing.BallBalancing`). The same targets are also run
through the ``continuous`` interpolation ``a_{t-1} + u adot_t``. The book's reading: the
desired trajectory is followed reasonably well. :func:`summarize` gives the tracking error
(RMS and largest, wrist and elbow) under both, relative to the RMS of the desired motion.

Measured (``statrl run fig8_4``, 5 trials of 20 random targets, ``systems/ball_balancing.yaml``
gains): with the book's formula the wrist's RMS error is 0.078 rad (0.44 of the RMS desired
angle; largest 0.75 rad) and the elbow's 0.069 rad (0.45; largest 0.57 rad). The printed
``a_t + u adot_t`` ends each cycle at ``2 a_t - a_{t-1}`` and then jumps to ``a_{t+1}``: the
arm follows the ramps but lags every jump, so the claim fails our 0.2 threshold. With the
``continuous`` interpolation the errors are 0.0033 rad (0.04) and 0.0026 rad (0.03), largest
0.026 rad: what the book's figure shows. Which one the book's simulator used we cannot tell;
the printed formula is the default.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats

from statrl_drake.drake.ball_balancing import BallBalancing, with_options
from statrl_drake.drake.scenario import load_scenario

NAME = "fig8_4"
REPRODUCES = "Figure 8.4: desired vs actual wrist trajectory under a random policy (PD at 2 ms)"
MODES = ("book", "continuous")
JOINTS = ("wrist_roll", "elbow_pitch")


@dataclass
class Config:
    """Settings of Figure 8.4."""

    n_trials: int = 5
    """Episodes of random targets (the book shows one)."""
    horizon: int = 20
    """Decisions (T = 20, 4 s)."""
    sigma: float = 0.1
    """Deviation of the random targets [rad] (the book's sigma_1)."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=1, horizon=5)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """One sequence of random targets, tracked under both interpolations."""
    rng = np.random.default_rng(seed)
    targets = config.sigma * rng.standard_normal((config.horizon, 2))
    out = {"targets": targets.tolist()}
    for mode in MODES:
        env = BallBalancing(with_options(load_scenario("ball_balancing"), interpolation=mode))
        _, _, info = env.simulate_targets(targets)
        err = info.joints[:, :2] - info.desired[:, :2]
        out[mode] = {
            "times": info.times.tolist(),
            "desired": info.desired[:, :2].tolist(),
            "actual": info.joints[:, :2].tolist(),
            "rms_error": np.sqrt(np.mean(err**2, axis=0)).tolist(),
            "max_error": np.max(np.abs(err), axis=0).tolist(),
            "rms_desired": np.sqrt(np.mean(info.desired[:, :2] ** 2, axis=0)).tolist(),
        }
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    out: dict = {"joints": list(JOINTS)}
    for mode in MODES:
        rms = np.array([t[mode]["rms_error"] for t in trials])
        mx = np.array([t[mode]["max_error"] for t in trials])
        ref = np.array([t[mode]["rms_desired"] for t in trials])
        out[mode] = {
            "rms_error": rms.mean(axis=0).tolist(),
            "max_error": mx.max(axis=0).tolist(),
            "relative_rms_error": (rms / ref).mean(axis=0).tolist(),
        }
    rel = out["book"]["relative_rms_error"][0]
    out["claim"] = {
        "claim": "the PD controller follows the book's desired wrist trajectory reasonably well",
        "measure": "wrist RMS tracking error / RMS of the desired angle (book interpolation)",
        "value": rel,
        "threshold": 0.2,
        "verdict": "supported" if rel < 0.2 else "not supported",
    }
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    path = pathlib.Path(out_dir) / "fig8_4.png"
    trial = trials[0]
    fig, axes = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    for ax, mode in zip(axes, MODES, strict=True):
        t = np.array(trial[mode]["times"])
        ax.plot(t, np.array(trial[mode]["desired"])[:, 0], "--", label="desired")
        ax.plot(t, np.array(trial[mode]["actual"])[:, 0], "-", label="actual")
        rms = summary[mode]["rms_error"][0]
        ax.set_title(f"wrist roll, {mode} interpolation (RMS error {rms:.3f} rad)", fontsize=9)
        ax.set_ylabel("angle [rad]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    stats.save_figure(fig, path)
    return [path]
