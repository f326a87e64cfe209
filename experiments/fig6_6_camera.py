"""Fig. 6.6 with the rewards read from a simulated camera (not in the book).

The protocol of ``fig6_6`` (§6.3: 20 x 150 training steps per round, 50 x 300 test steps,
soft-max ``eta = 10 - l + 1``, 405 kernels, ``gamma = 1``), with the training rewards
computed from the end-effector height that :class:`statrl_drake.drake.camera.AcrobotCamera`
estimates in a rendered, noisy image: Drake's ``RgbdSensor`` (VTK) looks along the bar,
OpenCV finds the red end effector, and its pixel row becomes a height. Sensor noise and an
occasional red glare (``camera_glare_prob`` per frame) make the detector's errors mostly
small with a heavy tail: the outliers come from perception, not from an assumed density.

Besides the learning curves, each trial measures the height error ``estimated - true`` on
random-policy episodes (``height_error``: quantiles, the share beyond 0.1 m, and a
histogram), which the figure shows on a log scale next to a Laplace and a Gaussian of the
same standard deviation. ``artifacts`` also writes a contact sheet of camera frames of the
final LAPI policy with the detection overlaid.

If Drake's VTK renderer cannot start on the machine, every trial fails with
:class:`~statrl_drake.drake.camera.CameraUnavailableError`.

Cost: a ``fig6_6`` run (about 8.5 CPU min for both methods) plus the rendering and detection
of 11 x 20 x 150 = 33,000 training frames per method (150-170 frames/s, about 3.5 CPU min
each); 2 runs in parallel took 9 min on the idle 2-core machine.

Measured (``statrl run fig6_6_camera --trials 2 --workers 2``, 2 of the 50 runs): test sum of
rewards of the final policies LSPI 10.9 (se 0.7), LAPI 15.3 (se 1.1); LAPI - LSPI +4.35,
one-sided paired t-test p = 0.12 (not significant with 2 runs); improvement over round 1:
LSPI +2.57 (p = 0.015), LAPI +6.92 (p = 0.085). The height estimate's absolute error over
the training frames: median 5 mm, 90 % 1.0 cm, 95 % 3.6 cm, 99 % 0.68 m, largest 1.13 m (the
glare blob's mis-detections make the outliers). In the direction of the book's claim for
outlying rewards, but 2 runs decide nothing.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import fig6_6, stats

NAME = "fig6_6_camera"
REPRODUCES = (
    "Fig. 6.6 variant (§6.3, not in the book): LSPI vs LAPI on the acrobot with training "
    "rewards from a Drake RgbdSensor image and OpenCV detection of the end effector"
)
ERROR_BINS = np.linspace(-1.5, 1.5, 61)


@dataclass
class Config(fig6_6.Config):
    """Fig. 6.6's settings with the camera reward model (defaults: the book's protocol)."""

    envs: tuple[str, ...] = ("camera",)
    """Reward models (``"camera"``; add ``"noise_free"`` for the reference curve)."""
    n_error_episodes: int = 5
    """Random-policy episodes (of ``horizon`` steps) whose height error is measured."""

    def quick(self) -> Config:
        return dataclasses.replace(super().quick(), n_error_episodes=1)


def height_errors(config: Config, rng: np.random.Generator) -> np.ndarray:
    """``estimated - true`` height [m] on random-policy episodes, per frame."""
    from statrl_drake.experiments.classic_lspi import features_for, make_env

    from statrl_drake.policies import GibbsPolicy

    camera = fig6_6.acrobot_camera(config.camera_pixel_noise, config.camera_glare_prob)
    features = features_for("acrobot")
    policy = GibbsPolicy(features, np.zeros(features.n_features), tau=1.0)
    _, info = make_env("acrobot").rollout_with_info(
        policy, config.n_error_episodes, config.horizon, rng
    )
    states = info.states[:, 1:]
    return (camera.measure(states, rng).height - camera.true_height(states)).reshape(-1)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    out = fig6_6.run_trial(config, seed, progress)
    err = height_errors(config, np.random.default_rng([seed, 99]))
    out["height_error"] = {
        "n": int(err.size),
        "sd": float(err.std()),
        "abs_quantiles": {
            str(q): float(np.quantile(np.abs(err), q)) for q in (0.5, 0.9, 0.95, 0.99, 1.0)
        },  # fmt: skip
        "share_beyond_0.1m": float(np.mean(np.abs(err) > 0.1)),
        "histogram": np.histogram(np.clip(err, -1.49, 1.49), ERROR_BINS)[0].tolist(),
    }
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    out = fig6_6.summarize(config, trials)
    errs = [t["height_error"] for t in trials]
    out["height_error"] = {
        "n": int(sum(e["n"] for e in errs)),
        "sd": float(np.sqrt(np.mean([e["sd"] ** 2 for e in errs]))),
        "share_beyond_0.1m": float(np.mean([e["share_beyond_0.1m"] for e in errs])),
        "abs_quantiles_mean": {
            q: float(np.mean([e["abs_quantiles"][q] for e in errs]))
            for q in errs[0]["abs_quantiles"]
        },
        "histogram": np.sum([e["histogram"] for e in errs], axis=0).tolist(),
        "bins": ERROR_BINS.tolist(),
    }
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    out_dir = pathlib.Path(out_dir)
    paths = [fig6_6.plot_curves(summary, out_dir / f"{NAME}.png", "Fig. 6.6 (camera rewards)")]
    he = summary["height_error"]
    counts = np.array(he["histogram"], dtype=float)
    bins = np.array(he["bins"])
    width = np.diff(bins)
    density = counts / max(counts.sum(), 1) / width
    centers = (bins[:-1] + bins[1:]) / 2
    fig, ax = stats.pyplot().subplots(figsize=(5.5, 3.6))
    ax.bar(centers, np.where(density > 0, density, np.nan), width=width, alpha=0.6,
           label=f"camera ({he['n']} frames)")  # fmt: skip
    sd = max(he["sd"], 1e-6)
    grid = np.linspace(bins[0], bins[-1], 400)
    b = sd / np.sqrt(2)
    ax.plot(grid, np.exp(-np.abs(grid) / b) / (2 * b), label=f"Laplace, sd {sd:.2f}")
    ax.plot(grid, np.exp(-(grid**2) / (2 * sd**2)) / (sd * np.sqrt(2 * np.pi)),
            label=f"Gaussian, sd {sd:.2f}")  # fmt: skip
    ax.set_yscale("log")
    ax.set_ylim(1e-3, None)
    ax.set_xlabel("estimated - true height [m]")
    ax.set_ylabel("density (log)")
    ax.set_title(f"camera height error; |error| > 0.1 m in {he['share_beyond_0.1m']:.1%}")
    ax.legend(fontsize=8)
    return [*paths, stats.save_figure(fig, out_dir / f"{NAME}_height_error.png")]


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """A contact sheet of 24 camera frames of trial 0's final LAPI (else LSPI) policy, and
    (with ``record``) its Meshcat recordings."""
    from statrl_drake.experiments.classic_lspi import features_for, make_env

    from statrl_drake.drake.camera import contact_sheet
    from statrl_drake.policies import GibbsPolicy

    out_dir = pathlib.Path(out_dir)
    env_name = config.envs[-1]
    method = "lapi" if "lapi" in config.methods else config.methods[0]
    run = trials[0][env_name][method]
    policy = GibbsPolicy(features_for("acrobot"), np.array(run["theta"]), tau=run["tau"])
    _, info = make_env("acrobot").rollout_with_info(
        policy, 1, min(config.test_horizon, 72), np.random.default_rng(0)
    )
    frames = info.states[0, 1::3][:24]
    camera = fig6_6.acrobot_camera(config.camera_pixel_noise, config.camera_glare_prob)
    sheet = out_dir / f"{NAME}_frames.png"
    contact_sheet(camera, frames, sheet, np.random.default_rng(1))
    paths = [sheet]
    if config.record:
        paths += fig6_6.record(config, trials[0], summary, out_dir / "acrobot.html")
    return paths


record = fig6_6.record
