"""Fig. 6.5 (§6.3): noisy training rewards of the acrobot against the end-effector height.

One set of training episodes (20 x 150 steps of the uniformly random policy, as in the
first policy-iteration round) on the Drake acrobot; each sample's reward is plotted
against its true height ``y``, with the noise-free profile of §6.3 (10 above 1.75 m, the
Gaussian bump on (1.5, 1.75], 0.001 below) as a line. Two noisy reward models:

- ``laplacian``: the book's, Laplacian noise of standard deviation 2 added w.p. 0.1;
- ``camera`` (optional, not in the book): the reward of the height the camera estimates
  (:mod:`statrl_drake.drake.camera`).

Not in the book: the episodes start from uniformly random angles (``start="uniform"``),
so the samples cover the whole height range 0.55-1.85 m and the profile is visible; from
the book's hanging start a random policy stays below 1.5 m almost always
(``start="hanging"`` gives that).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats

NAME = "fig6_5"
REPRODUCES = "Fig. 6.5 (§6.3): acrobot training rewards with Laplacian noise against the height"


@dataclass
class Config:
    """Settings of Fig. 6.5."""

    n_trials: int = 1
    """Independent sample sets (the book shows one)."""
    n_episodes: int = 20
    """Training episodes."""
    horizon: int = 150
    """Steps per episode."""
    noise_prob: float = 0.1
    """Probability of Laplacian noise per reward."""
    noise_std: float = 2.0
    """Standard deviation of the Laplacian noise."""
    start: str = "uniform"
    """``"uniform"``: angles uniform on [-pi, pi), at rest; ``"hanging"``: the task's start."""
    camera: bool = True
    """Also compute the camera-estimated rewards."""
    camera_pixel_noise: float = 12.0
    """Per-pixel sensor noise of the camera (0-255 scale)."""
    camera_glare_prob: float = 0.05
    """Probability of a red glare per frame."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_episodes=2, horizon=20)


def _uniform_start(rng: np.random.Generator) -> np.ndarray:
    return np.array([*rng.uniform(-np.pi, np.pi, 2), 0.0, 0.0])


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """The rewards of one set of episodes; ``progress(done, total)`` after the rollouts and
    after each episode's camera frames (most of the time)."""
    from statrl_drake.experiments.classic_lspi import features_for, make_env

    from statrl_drake.drake.rewards import acrobot_height_reward
    from statrl_drake.envs.reward_noise import laplacian_outliers
    from statrl_drake.policies import GibbsPolicy
    from statrl_drake.rollout import FunctionSampler

    if config.start not in ("uniform", "hanging"):
        raise ValueError(f"start must be 'uniform' or 'hanging', got {config.start!r}")
    total = 1 + (config.n_episodes if config.camera else 0)

    def report(done: int) -> None:
        if progress is not None:
            progress(done, total)

    rng = np.random.default_rng(seed)
    env = make_env("acrobot")
    features = features_for("acrobot")
    policy = GibbsPolicy(features, np.zeros(features.n_features), tau=1.0)
    sampler = FunctionSampler(_uniform_start) if config.start == "uniform" else None
    episodes, info = env.rollout_with_info(
        policy, config.n_episodes, config.horizon, rng, initial_state_sampler=sampler
    )
    states = info.states[:, 1:]
    report(1)
    height = env.end_effector_height(states)
    clean = acrobot_height_reward(height)
    if not np.allclose(clean, episodes.rewards):
        raise AssertionError("the env's rewards differ from the height profile of §6.3")
    noisy, hit = laplacian_outliers(clean, rng, config.noise_prob, config.noise_std)
    out = {
        "height": height.ravel().tolist(),
        "reward": clean.ravel().tolist(),
        "laplacian": noisy.ravel().tolist(),
        "laplacian_hit": hit.ravel().tolist(),
    }
    if config.camera:
        from statrl_drake.drake.camera import AcrobotCamera

        cam = AcrobotCamera(pixel_noise=config.camera_pixel_noise,
                            glare_prob=config.camera_glare_prob)  # fmt: skip
        measured = []
        for i, episode in enumerate(states):  # the frames in the same order as all at once
            measured.append(cam.measure(episode, rng).height)
            report(2 + i)
        camera_height = np.stack(measured)
        out["camera_height"] = camera_height.ravel().tolist()
        out["camera"] = acrobot_height_reward(camera_height).ravel().tolist()
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    """Per reward model: share of corrupted rewards, mean |error| and the largest error."""
    out: dict = {"n_samples": sum(len(t["reward"]) for t in trials)}
    clean = np.concatenate([t["reward"] for t in trials])
    height = np.concatenate([t["height"] for t in trials])
    out["share_above_1.5m"] = float(np.mean(height > 1.5))
    for model in ("laplacian", "camera"):
        if model not in trials[0]:
            continue
        err = np.concatenate([t[model] for t in trials]) - clean
        out[model] = {
            "share_changed": float(np.mean(np.abs(err) > 1e-12)),
            "mean_abs_error": float(np.mean(np.abs(err))),
            "max_abs_error": float(np.max(np.abs(err))),
            "sd_error": float(np.std(err)),
        }
    if "camera_height" in trials[0]:
        herr = np.concatenate([t["camera_height"] for t in trials]) - height
        out["camera_height_error"] = {
            "median_abs": float(np.median(np.abs(herr))),
            "q99_abs": float(np.quantile(np.abs(herr), 0.99)),
            "share_beyond_0.1m": float(np.mean(np.abs(herr) > 0.1)),
        }
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    from statrl_drake.drake.rewards import acrobot_height_reward

    t = trials[0]
    panels = ["laplacian"] + (["camera"] if "camera" in t else [])
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 3.8), squeeze=False)
    grid = np.linspace(0.55, 1.85, 500)
    height = np.array(t["height"])
    for ax, model in zip(axes[0], panels, strict=True):
        ax.plot(height, t[model], "o", mfc="none", ms=3, alpha=0.6, label=f"{model} samples")
        ax.plot(grid, acrobot_height_reward(grid), "k-", lw=1.5, label="noise-free reward")
        ax.set_xlabel("height of the end effector y [m]")
        ax.set_ylabel("immediate reward")
        ax.set_title({"laplacian": "Laplacian noise (book)", "camera": "camera estimate"}[model])
        ax.legend(fontsize=8, loc="upper left")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Fig. 6.5: {len(height)} training samples (start: {config.start})")
    path = pathlib.Path(out_dir) / f"{NAME}.png"
    stats.save_figure(fig, path)
    return [path]
