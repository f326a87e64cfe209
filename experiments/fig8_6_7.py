"""Figures 8.6 and 8.7: trajectories of the NIW and the RRR policy after 10 iterations (§8.3).

Each trial learns with NIW (``nu = 0``) and with RRR (``nu`` by IWCV) from the same seed, 10
iterations of 10 episodes (as in Fig. 8.5, :mod:`statrl_drake.experiments._ch8`), then runs
one test episode of each final policy from the same start: wrist angle ``alpha_roll``, elbow
angle ``alpha_pitch``, the ball's position on both tray axes, and the reward of each axis.
The book's reading: under NIW the ball passes the tray's centre and does not stop; RRR brings
it to the centre along the roll axis, while its pitch axis looks like NIW's. :func:`summarize`
measures this by the mean ``|x|`` over the last second of each axis and the returns.

Measured (``statrl run fig8_6_7``, 1 trial, the book's interpolation): the final test returns
(20 episodes) are 1.26 for NIW and 1.33 for RRR (the initial policy: about 1.4; the
two-axis maximum 36.4); in both examples the ball leaves the tray at step 2 (0.4 s), so the
book's contrast between the two policies is not reproduced: with ``sigma`` near 0.1 rad the
target noise alone throws the ball off this tray within a second, and 10 iterations of 10
episodes do not shrink it (see :mod:`statrl_drake.experiments.fig8_5`).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _ch8, stats

NAME = "fig8_6_7"
REPRODUCES = "Figures 8.6-8.7: wrist, elbow, ball and reward trajectories of NIW and RRR policies"
METHODS = ("niw", "rrr")


@dataclass
class Config(_ch8.LearningFields):
    """Settings of Figures 8.6-8.7 (the book shows one typical example of each)."""

    n_trials: int = 1
    """Independent learning runs (each gives one example episode per method); the example
    is the policy after ``n_iterations`` updates (the book: after the 10th), scored on
    ``test_episodes`` fresh episodes."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_iterations=1, n_episodes=5, horizon=5, test_episodes=2)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    env = _ch8.make_env(config.interpolation, config.pitch_axis_sign)
    learn = dataclasses.replace(config, test_episodes=0)
    out = {}
    for i, method in enumerate(METHODS):
        report = None
        if progress is not None:

            def report(k, i=i):
                progress(i * config.n_iterations + k, len(METHODS) * config.n_iterations)

        result = _ch8.run_method(method, env, learn, seed, report)
        policy = _ch8.policy_of(method, result["final"], config.kernel_centers)
        test_rng = np.random.default_rng([seed, 1])
        tests = env.rollout(policy, config.test_episodes, config.horizon, test_rng)
        episodes, infos = env.rollout_with_info(
            policy, 1, config.horizon, np.random.default_rng([seed, 2]), trace=True
        )
        info = infos[0]
        rewards = env.subsystem_rewards(episodes)[:, 0]  # (2, T)
        last = max(1, int(round(1.0 / env.control_period)))
        out[method] = {
            "final": result["final"],
            "nu": result["nu"],
            "test_return": float(np.mean(tests.returns(config.gamma))),
            "times": info.times.tolist(),
            "joints": info.joints[:, :2].tolist(),
            "ball": info.ball[:, :2].tolist(),
            "decision_times": (np.arange(config.horizon) * env.control_period).tolist(),
            "rewards": rewards.tolist(),
            "fell_at": info.fell_at,
            "final_abs_x": np.mean(np.abs(episodes.states[0, -last:, [0, 2]]), axis=1).tolist(),
        }
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    out: dict = {"methods": list(METHODS), "axes": ["roll", "pitch"]}
    for key in ("test_return",):
        out[key] = {m: float(np.mean([t[m][key] for t in trials])) for m in METHODS}
    out["final_abs_x"] = {
        m: np.mean([t[m]["final_abs_x"] for t in trials], axis=0).tolist() for m in METHODS
    }
    out["fell"] = {m: int(sum(t[m]["fell_at"] >= 0 for t in trials)) for m in METHODS}
    niw_roll = [t["niw"]["final_abs_x"][0] for t in trials]
    rrr_roll = [t["rrr"]["final_abs_x"][0] for t in trials]
    out["claims"] = [
        stats.paired(
            niw_roll,
            rrr_roll,
            "RRR holds the ball nearer the centre on the roll axis than NIW "
            "(mean |x_roll| over the last second)",
            "niw",
            "rrr",
        ),  # fmt: skip
        stats.paired(
            [t["rrr"]["test_return"] for t in trials],
            [t["niw"]["test_return"] for t in trials],
            "RRR's final policy has the higher test return",
            "rrr",
            "niw",
        ),  # fmt: skip
    ]
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    paths = []
    trial = trials[0]
    for method, number in zip(METHODS, ("8_6", "8_7"), strict=True):
        r = trial[method]
        path = pathlib.Path(out_dir) / f"fig{number}.png"
        fig, axes = plt.subplots(4, 1, figsize=(6.4, 7.6), sharex=True)
        t = np.array(r["times"])
        joints, ball = np.array(r["joints"]), np.array(r["ball"])
        axes[0].plot(t, joints[:, 0])
        axes[0].set_ylabel("wrist roll [rad]")
        axes[1].plot(t, joints[:, 1])
        axes[1].set_ylabel("elbow pitch [rad]")
        axes[2].plot(t, ball[:, 0], label="x_roll (tray y)")
        axes[2].plot(t, ball[:, 1], label="x_pitch (tray x)")
        axes[2].axhline(0.0, color="k", lw=0.5)
        axes[2].set_ylim(-0.3, 0.3)
        axes[2].set_ylabel("ball x [m]")
        axes[2].legend(fontsize=7)
        td = np.array(r["decision_times"]) + config_period(trial, method)
        rewards = np.array(r["rewards"])
        axes[3].step(td, rewards[0], where="post", label="roll")
        axes[3].step(td, rewards[1], where="post", label="pitch")
        axes[3].set_ylabel("reward")
        axes[3].set_xlabel("time [s]")
        axes[3].legend(fontsize=7)
        for ax in axes:
            ax.grid(alpha=0.3)
        label = _ch8.METHOD_LABELS[method]
        fell = "" if r["fell_at"] < 0 else f", ball off the tray at step {r['fell_at']}"
        axes[0].set_title(f"{label} after {config.n_iterations} iterations{fell}", fontsize=9)
        stats.save_figure(fig, path)
        paths.append(path)
    return paths


def config_period(trial: dict, method: str) -> float:
    """The control period, from the decision times (the reward of step t arrives at t+1)."""
    d = trial[method]["decision_times"]
    return float(d[1] - d[0]) if len(d) > 1 else 0.2


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir) / "fig8_8.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of the trial's RRR policy balancing the ball (Fig. 8.8)."""
    env = _ch8.make_env(config.interpolation, config.pitch_axis_sign)
    env.record(_ch8.policy_of("rrr", trial["rrr"]["final"], config.kernel_centers), path, seed=0)
    return [pathlib.Path(path)]
