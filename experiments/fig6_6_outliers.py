"""How far the reward outliers of §6.3 move LSPI's and LAPI's acrobot evaluations (not in the book).

``fig6_6`` compares the two methods by the returns of the policies they learn. On this
package's acrobot those policies stay close to the uniformly random one, so that comparison
cannot show the mechanism the chapter is about. This experiment isolates it: it evaluates one
policy on one batch of samples, once with the noise-free rewards and again under many
independent draws of the book's outliers (Laplacian, mean 0, standard deviation 2, with
probability 0.1), and measures how far each draw moves each method's Q-function and the
policies built from it.

Per trial: 20 episodes of 150 steps of the uniformly random policy on the Drake acrobot (the
samples of the book's first round); the Bellman-residual model over the book's 405 kernels
(width pi, ``gamma = 1``) fitted under the squared loss (LSPI) and the absolute loss (LAPI,
Frisch-Newton interior point); ``n_noise`` outlier draws shared by both methods. On the
sampled states, per method and draw:

- ``greedy_agreement``: the share of states whose greedy action is the noise-free fit's;
- ``q_change``: the root mean square of ``Q_noisy - Q_clean`` over states and actions,
  divided by the root mean square of ``Q_clean``'s deviation from its own mean (so 1 means the
  outliers move Q by as much as Q varies), and ``q_change_abs``, the same without the division;
- ``policy_tv``: the mean total-variation distance between the soft-max policies of the two
  fits, at each temperature of ``temperatures`` (the book uses ``eta = 10`` in the first round
  and 1 in the tenth).

And the diagnostics that say what ``fig6_6``'s returns can show on this arm, from the
noise-free fits: the median action gap (largest minus second-largest Q-value of a state), the
mean largest action probability of the soft-max policy at each temperature, the share of
states that no kernel covers (every kernel value below 0.01: there Q is nearly 0 whatever the
data), the 90 % quantile of the joint speeds (the kernel centres sit at 0 and +-pi rad/s)
and the share of steps in the rewarded heights (above 1.75 m: reward 10; above 1.5 m: the
Gaussian bump). The squared-loss systems at ``gamma = 1`` are ill-conditioned (condition
numbers around 1e15, which the solver regularises with a relative jitter of about 1e-12 and
reports; ``condition`` in the summary): the fits are what LSPI computes in ``fig6_6`` as well.

The claim tested (the chapter's mechanism): LSPI's evaluation is moved more by the outliers
than LAPI's (paired t-tests over trials, one-sided, on ``greedy_agreement`` and ``q_change``).

Cost: 3,000 simulated steps and 2 x (1 + ``n_noise``) fits a trial; the absolute-loss fits
(0.5-0.6 s each) dominate: about 8 CPU s a trial with the defaults (``statrl run
fig6_6_outliers``: 20 trials in 2.5 min on one core).

Measured (``statrl run fig6_6_outliers``, 20 batches x 10 outlier draws; mean, standard error):

================================  ================  ================
measure                           LSPI              LAPI
================================  ================  ================
greedy actions kept               0.489 (0.015)     0.576 (0.012)
rms Q change                      0.458 (0.009)     0.112 (0.009)
rms Q change / Q spread           1.24 (0.25)       2.18 (0.27)
policy TV at eta = 10 / 1         0.0060 / 0.048    0.0007 / 0.0060
median action gap (noise-free)    0.0080            0.00033
largest probability, eta = 10/1   0.337 / 0.359     0.334 / 0.337
================================  ================  ================

So the outliers do move LSPI's evaluation more: it keeps fewer of its greedy actions (+0.087,
p = 5e-8) and its Q-values move four times as much in absolute terms. But relative to what
each Q-function varies, LAPI's moves more (p = 0.996 against the claim), because LAPI's
noise-free Q is nearly flat: only 1.9 % of the random policy's steps are above 1.5 m (0.19 %
above 1.75 m) — fewer than the 10 % of outliers — so the absolute loss, which fits the median
of the residuals, treats the real rewards as it treats outliers and fits the 0.001 of the other
98 %. And neither matters to the policies: the median action gaps are 125 to 30,000 times
smaller than the book's temperatures, so every soft-max policy is within 0.03 of uniform
(largest action probability 0.334-0.359 of 1/3), and the outliers change it by a total
variation of 0.0007-0.048.
39 % of the visited states lie outside every kernel (the joints turn at up to 10 and 23 rad/s,
90 % quantiles; the centres sit at 0 and +-pi rad/s with width pi). This is why ``fig6_6``'s
returns stay near the random policy's for both methods, with or without outliers.
"""

from __future__ import annotations

import dataclasses
import pathlib
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.special
from statrl_drake.experiments import stats
from statrl_drake.experiments.classic_lspi import features_for, make_env, task_spec

NAME = "fig6_6_outliers"
REPRODUCES = (
    "§6.3 mechanism (not in the book): how far the book's reward outliers move LSPI's and "
    "LAPI's evaluation of one acrobot batch, and why fig6_6's returns cannot show it"
)
METHODS = {"lspi": "squared", "lapi": "absolute"}
GAP_BINS = np.logspace(-7, 2, 46)


@dataclass
class Config:
    """Settings of the outlier-sensitivity measurement (defaults: the book's sample sizes)."""

    n_trials: int = 20
    """Independent batches (each with its own outlier draws)."""
    n_episodes: int = 20
    """Episodes of the uniformly random policy per batch (the book's round size)."""
    horizon: int = 150
    """Episode length (the book's training length)."""
    n_noise: int = 10
    """Independent outlier draws per batch, shared by both methods."""
    noise_prob: float = 0.1
    """Probability that a reward receives Laplacian noise (the book: 0.1)."""
    noise_std: float = 2.0
    """Standard deviation of the Laplacian noise (the book: 2)."""
    temperatures: tuple[float, ...] = (10.0, 1.0)
    """Soft-max temperatures at which policies are compared (the book's first and last)."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=1, n_episodes=3, horizon=30, n_noise=2)


def _check(config: Config) -> None:
    if config.n_noise < 1:
        raise ValueError(f"n_noise must be >= 1, got {config.n_noise}")
    if not config.temperatures or not all(t > 0 and np.isfinite(t) for t in config.temperatures):
        raise ValueError(f"temperatures must be finite and > 0, got {config.temperatures}")


def _softmax(q: np.ndarray, tau: float) -> np.ndarray:
    return scipy.special.softmax(q / tau, axis=1)


def _fit(episodes, features, policy, gamma, loss):
    from statrl_drake.value import IllConditionedWarning, fit_q

    with warnings.catch_warnings():
        # gamma = 1 makes the squared-loss system singular up to jitter; the fit reports it
        warnings.simplefilter("ignore", IllConditionedWarning)
        return fit_q(episodes, features, policy, gamma, loss=loss)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """One batch: the noise-free and ``n_noise`` noisy fits of both methods, and their
    differences on the batch's states."""
    from statrl_drake.envs.reward_noise import laplacian_outliers
    from statrl_drake.policies import GibbsPolicy

    _check(config)
    rng = np.random.default_rng(seed)
    spec = task_spec("acrobot")
    env = make_env("acrobot")
    features = features_for("acrobot")
    uniform = GibbsPolicy(features, np.zeros(features.n_features), tau=1.0)
    episodes = env.rollout(uniform, config.n_episodes, config.horizon, rng)
    states = episodes.states[:, :-1].reshape(-1, episodes.state_dim)
    phi_s = features.state_features(states)
    noisy = [
        laplacian_outliers(episodes.rewards, rng, config.noise_prob, config.noise_std)[0]
        for _ in range(config.n_noise)
    ]
    total = len(METHODS) * (1 + config.n_noise)
    done = 0
    out: dict = {"diagnostics": _coverage(states, phi_s, episodes.rewards)}
    for method, loss in METHODS.items():
        clean_fit = _fit(episodes, features, uniform, spec.gamma, loss)
        q_clean = features.q_values_from_state_features(phi_s, clean_fit.theta)
        done += 1
        if progress is not None:
            progress(done, total)
        spread = float(np.sqrt(np.mean((q_clean - q_clean.mean()) ** 2)))
        greedy_clean = q_clean.argmax(axis=1)
        agree, change, change_abs = [], [], []
        tv: dict = {str(t): [] for t in config.temperatures}
        for rewards in noisy:
            fit = _fit(episodes.replace(rewards=rewards), features, uniform, spec.gamma, loss)
            q = features.q_values_from_state_features(phi_s, fit.theta)
            if not np.all(np.isfinite(q)):
                raise FloatingPointError(f"{method}: non-finite Q-values from a noisy fit")
            agree.append(float(np.mean(q.argmax(axis=1) == greedy_clean)))
            rms = float(np.sqrt(np.mean((q - q_clean) ** 2)))
            change_abs.append(rms)
            change.append(rms / max(spread, 1e-300))
            for t in config.temperatures:
                d = 0.5 * np.abs(_softmax(q, t) - _softmax(q_clean, t)).sum(axis=1)
                tv[str(t)].append(float(d.mean()))
            done += 1
            if progress is not None:
                progress(done, total)
        top2 = np.sort(q_clean, axis=1)[:, -2:]
        gaps = top2[:, 1] - top2[:, 0]
        out[method] = {
            "greedy_agreement": float(np.mean(agree)),
            "q_change": float(np.mean(change)),
            "q_change_abs": float(np.mean(change_abs)),
            "policy_tv": {t: float(np.mean(v)) for t, v in tv.items()},
            "action_gap_median": float(np.median(gaps)),
            "action_gap_hist": np.histogram(np.clip(gaps, GAP_BINS[0], GAP_BINS[-1]), GAP_BINS)[
                0
            ].tolist(),
            "max_probability": {
                str(t): float(_softmax(q_clean, t).max(axis=1).mean()) for t in config.temperatures
            },
            "q_spread": spread,
            # the squared-loss system's condition number; the loss programs have none
            "condition": float(clean_fit.condition) if loss == "squared" else None,
        }
    return out


def _coverage(states: np.ndarray, phi_s: np.ndarray, rewards: np.ndarray) -> dict:
    """How much of the visited state space the book's kernels cover (``phi_s``: the state
    features, each kernel's value), and the reward mix."""
    k_max = phi_s.max(axis=1)
    return {
        "uncovered_share": float(np.mean(k_max < 0.01)),
        "speed_q90": [float(np.quantile(np.abs(states[:, i]), 0.9)) for i in (2, 3)],
        "share_above_1_75": float(np.mean(rewards > 1.0)),
        "share_above_1_5": float(np.mean(rewards > 0.0011)),
        "return_per_episode": float(rewards.sum(axis=1).mean()),
    }


def summarize(config: Config, trials: list[dict]) -> dict:
    """Per method the means and standard errors over trials of every measure; the
    diagnostics; ``claims``: LSPI moved more than LAPI (greedy agreement and Q change)."""
    n = len(trials)

    def mean_se(values) -> list[float]:
        return list(stats.mean_se(values))

    out: dict = {"n_runs": n, "methods": list(METHODS), "temperatures": list(config.temperatures)}
    for m in METHODS:
        rows = [t[m] for t in trials]
        out[m] = {
            "greedy_agreement": mean_se([r["greedy_agreement"] for r in rows]),
            "q_change": mean_se([r["q_change"] for r in rows]),
            "q_change_abs": mean_se([r["q_change_abs"] for r in rows]),
            "policy_tv": {
                str(t): mean_se([r["policy_tv"][str(t)] for r in rows]) for t in config.temperatures
            },
            "max_probability": {
                str(t): mean_se([r["max_probability"][str(t)] for r in rows])
                for t in config.temperatures
            },
            "action_gap_median": mean_se([r["action_gap_median"] for r in rows]),
            "action_gap_hist": np.sum([r["action_gap_hist"] for r in rows], axis=0).tolist(),
            "condition_median": (
                float(np.median([r["condition"] for r in rows]))
                if METHODS[m] == "squared"
                else None
            ),
        }
    diag = [t["diagnostics"] for t in trials]
    out["diagnostics"] = {
        k: mean_se([d[k] for d in diag])
        for k in ("uncovered_share", "share_above_1_75", "share_above_1_5", "return_per_episode")
    }
    out["diagnostics"]["speed_q90"] = [
        mean_se([d["speed_q90"][i] for d in diag])[0] for i in (0, 1)
    ]
    a = lambda m, k: [t[m][k] for t in trials]  # noqa: E731
    out["claims"] = {
        "lspi_greedy_actions_move_more": stats.paired(
            a("lapi", "greedy_agreement"),
            a("lspi", "greedy_agreement"),
            "outliers change LSPI's greedy actions more than LAPI's",
            "lapi",
            "lspi",
        ),
        "lspi_q_moves_more": stats.paired(
            a("lspi", "q_change"),
            a("lapi", "q_change"),
            "outliers move LSPI's Q-function more than LAPI's (relative to its spread)",
            "lspi",
            "lapi",
        ),
    }
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    path = pathlib.Path(out_dir) / f"{NAME}.png"
    fig, (ax1, ax2) = stats.pyplot().subplots(1, 2, figsize=(11.0, 4.0))
    colors = {"lspi": "tab:blue", "lapi": "tab:red"}
    labels = ["greedy actions\nchanged"]
    labels += [f"policy TV\neta = {t:g}" for t in config.temperatures]
    x = np.arange(len(labels))
    for i, m in enumerate(METHODS):
        s = summary[m]
        vals = [1 - s["greedy_agreement"][0]]
        errs = [s["greedy_agreement"][1]]
        for t in config.temperatures:
            vals.append(s["policy_tv"][str(t)][0])
            errs.append(s["policy_tv"][str(t)][1])
        q, qa = s["q_change"][0], s["q_change_abs"][0]
        ax1.bar(
            x + (i - 0.5) * 0.38,
            vals,
            0.38,
            yerr=errs,
            capsize=3,
            color=colors[m],
            label=f"{m.upper()}: rms Q change {qa:.3g} ({q:.2f} x its spread)",
        )
    ax1.set_xticks(x, labels, fontsize=8)
    ax1.set_ylabel("share of states / total variation (mean over runs)")
    ax1.set_ylim(0, 1)
    ax1.set_title("what the outliers move (one batch, noise-free vs noisy rewards)", fontsize=9)
    ax1.legend()
    ax1.grid(axis="y", alpha=0.3)
    centres = np.sqrt(GAP_BINS[:-1] * GAP_BINS[1:])
    for m in METHODS:
        h = np.asarray(summary[m]["action_gap_hist"], dtype=float)
        ax2.step(centres, h / max(h.sum(), 1), where="mid", color=colors[m], label=m.upper())
    for t in config.temperatures:
        ax2.axvline(t, color="k", ls="--", lw=0.8)
        ax2.text(t, ax2.get_ylim()[1] * 0.95, f" eta = {t:g}", fontsize=8, va="top")
    ax2.set_xscale("log")
    ax2.set_xlabel(
        "action gap of the noise-free fit, Q(best) - Q(second) (log scale;\n"
        f"the first bin holds every gap below {GAP_BINS[0]:g}: states no kernel covers)"
    )
    ax2.set_ylabel("share of sampled states")
    ax2.set_title("action gaps against the book's soft-max temperatures", fontsize=9)
    ax2.legend(loc="upper left")
    ax2.grid(alpha=0.3)
    d = summary["diagnostics"]
    fig.suptitle(
        f"Acrobot, uniformly random policy's samples, {summary['n_runs']} runs: "
        f"{100 * d['uncovered_share'][0]:.0f} % of visited states outside every kernel, "
        f"{100 * d['share_above_1_75'][0]:.2f} % of steps above 1.75 m",
        fontsize=9,
    )
    return [stats.save_figure(fig, path)]
