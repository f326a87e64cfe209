"""Fig. 6.2 (§6.2.2): the 4-state MDP, a safe move against a gamble, under every loss.

From ``s0`` left always pays ``+0.1``; right pays ``-1`` with probability 0.9999 and
``+20,000`` with probability 0.0001 (:func:`statrl_drake.envs.gamble.gamble_mdp`). One
decision, so ``Q(s0, a)`` is a location estimate of the reward of ``a``: least squares gives
the mean (left 0.1, right 1.0001: it gambles), least absolute the median (left 0.1, right
-1: it plays safe); with the rewards negated the choices swap.

Two fits per loss and reward sign:

- ``exact``: the Bellman-residual program on the reward *distribution* itself, one row per
  outcome weighted by its probability (row weights of :func:`statrl_drake.value.solve_q`),
  which is the book's large-sample statement;
- ``sampled`` (per trial): ``n_samples`` one-step episodes of the uniform policy, fitted
  as LSPI/LAPI would (squared and absolute loss by default). With 50,000 samples, about
  25,000 go right and the jackpot appears 2.5 times on average; least squares gambles
  when it appears at least twice (probability 0.71), the median never moves: the sampling
  side of the book's point.

The other losses of §6.4 are fitted too (Huber kappa = 1, pinball tau = 0.1 and 0.9 —
the book's sign convention, so tau = 0.1 is the 90th percentile —, deadzone epsilon = 0.5,
Chebyshev, CVaR beta = 0.9). Features: an indicator of ``s0`` per action (Gaussian of width
0.05 on the state label), zero at the absorbing states, so ``Q(s0, a) = theta_a``.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats

NAME = "fig6_2"
REPRODUCES = (
    "Fig. 6.2 / §6.2.2: the 4-state MDP; Q-values and choices under squared vs absolute "
    "(and the other ch. 6) losses, original and negated rewards"
)
LOSS_SET: dict[str, tuple[str, dict | None]] = {
    "squared": ("squared", None),
    "absolute": ("absolute", None),
    "huber": ("huber", {"kappa": 1.0}),
    "pinball_tau0.1": ("pinball", {"tau": 0.1}),
    "pinball_tau0.9": ("pinball", {"tau": 0.9}),
    "deadzone": ("deadzone", {"epsilon": 0.5}),
    "chebyshev": ("chebyshev", None),
    "cvar_beta0.9": ("cvar", {"beta": 0.9}),
}
VARIANTS = ("original", "negated")
ACTIONS = ("left", "right")


@dataclass
class Config:
    """Settings of the Fig. 6.2 illustration."""

    n_trials: int = 20
    """Sampled data sets (the exact fit does not depend on the trial)."""
    n_samples: int = 50_000
    """One-step episodes per sampled data set (uniform over left and right)."""
    losses: tuple[str, ...] = tuple(LOSS_SET)
    """Keys of :data:`LOSS_SET` fitted on the exact distribution."""
    sampled_losses: tuple[str, ...] = ("squared", "absolute")
    """Keys fitted on every sampled data set too (a 50,000-row LP takes seconds)."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2, n_samples=2_000)


def _features():
    from statrl_drake.features import GaussianKernel, StateActionCopy

    return StateActionCopy(GaussianKernel(np.array([[1.0]]), sigma=0.05), 2)


def exact_q(loss_key: str, negate: bool) -> list[float]:
    """``[Q(s0, left), Q(s0, right)]`` fitted on the outcome distribution."""
    from statrl_drake.envs.gamble import gamble_mdp
    from statrl_drake.value import solve_q
    from statrl_drake.value.lspi import BellmanDesign

    mdp = gamble_mdp(negate)
    rows, rewards, probs = [], [], []
    for a in (0, 1):
        for s_next in range(4):
            p = mdp.transitions[0, a, s_next] / 2  # the uniform policy picks a w.p. 1/2
            if p > 0:
                rows.append([1.0, 0.0] if a == 0 else [0.0, 1.0])
                rewards.append(mdp.rewards[0, a, s_next])
                probs.append(p)
    phi = np.array(rows)
    weights = np.array(probs) * len(probs)  # mean one, as importance weights are
    design = BellmanDesign(phi, phi, np.array(rewards), np.zeros(len(rows), int), weights)
    loss, params = LOSS_SET[loss_key]
    return solve_q(design, loss=loss, loss_params=params).theta.tolist()


def sampled_q(config: Config, loss_key: str, negate: bool, rng: np.random.Generator) -> list:
    from statrl_drake.envs.gamble import gamble_mdp
    from statrl_drake.policies import UniformPolicy
    from statrl_drake.value import fit_q

    episodes = gamble_mdp(negate).rollout(UniformPolicy(2), config.n_samples, 1, rng)
    features = _features()
    loss, params = LOSS_SET[loss_key]
    fit = fit_q(episodes, features, UniformPolicy(2), 0.9, loss=loss, loss_params=params)
    return features.q_values(np.array([[1.0]]), fit.theta)[0].tolist()


def run_trial(config: Config, seed: int, progress=None) -> dict:
    out: dict = {"sampled": {}, "jackpots": {}}
    for v, variant in enumerate(VARIANTS):
        negate = variant == "negated"
        out["sampled"][variant] = {}
        for key in config.sampled_losses:
            # Every loss sees the same data set of this trial and variant.
            rng = np.random.default_rng([seed, v])
            out["sampled"][variant][key] = sampled_q(config, key, negate, rng)
        from statrl_drake.envs.gamble import gamble_mdp
        from statrl_drake.policies import UniformPolicy

        ep = gamble_mdp(negate).rollout(
            UniformPolicy(2), config.n_samples, 1, np.random.default_rng([seed, v])
        )
        out["jackpots"][variant] = int(np.sum(ep.states[:, 1, 0] == 4.0))
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    """``q``: loss -> variant -> action -> exact Q; ``choice`` the exact argmax;
    ``q_sampled_mean`` and ``right_share`` over the sampled data sets; ``claims``."""
    q: dict = {}
    choice: dict = {}
    q_sampled: dict = {}
    right_share: dict = {}
    for key in config.losses:
        q[key], choice[key] = {}, {}
        if key in config.sampled_losses:
            q_sampled[key], right_share[key] = {}, {}
        for variant in VARIANTS:
            values = exact_q(key, variant == "negated")
            q[key][variant] = dict(zip(ACTIONS, values, strict=True))
            choice[key][variant] = ACTIONS[int(np.argmax(values))]
            if key not in trials[0]["sampled"][variant]:
                continue
            s = np.array([t["sampled"][variant][key] for t in trials])
            q_sampled[key][variant] = dict(zip(ACTIONS, s.mean(axis=0).tolist(), strict=True))
            right_share[key][variant] = float(np.mean(s[:, 1] > s[:, 0]))
    claims = {}
    if {"squared", "absolute"} <= set(config.losses) & set(config.sampled_losses):
        expected = {("squared", "original"): "right", ("absolute", "original"): "left",
                    ("squared", "negated"): "left", ("absolute", "negated"): "right"}  # fmt: skip
        for (key, variant), want in expected.items():
            claims[f"{key}_{variant}_chooses_{want}"] = {
                "exact": choice[key][variant] == want,
                "sampled_share": right_share[key][variant] if want == "right"
                else 1.0 - right_share[key][variant],
            }  # fmt: skip
    return {
        "q": q,
        "choice": choice,
        "q_sampled_mean": q_sampled,
        "right_share": right_share,
        "jackpots_mean": {v: float(np.mean([t["jackpots"][v] for t in trials])) for v in VARIANTS},
        "book": {
            "squared": {"left": 0.1, "right": 1.0001},
            "absolute": {"left": 0.1, "right": -1.0},
        },  # fmt: skip
        "claims": claims,
        "n_samples": config.n_samples,
        "n_runs": len(trials),
    }


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    keys = list(summary["q"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for ax, variant in zip(axes, VARIANTS, strict=True):
        left = np.array([summary["q"][k][variant]["left"] for k in keys])
        right = np.array([summary["q"][k][variant]["right"] for k in keys])
        x = np.arange(len(keys))
        ax.bar(x - 0.2, left, 0.4, label="Q(s0, left)")
        ax.bar(x + 0.2, right, 0.4, label="Q(s0, right)")
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xticks(x, keys, rotation=35, ha="right", fontsize=8)
        for i, k in enumerate(keys):
            ax.annotate(summary["choice"][k][variant], (i, max(left[i], right[i])),
                        ha="center", va="bottom", fontsize=7)  # fmt: skip
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(f"{variant} rewards (exact distribution)")
        ax.set_ylabel("Q (symlog)")
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 6.2: mean (squared) gambles, median (absolute) plays safe")
    path = pathlib.Path(out_dir) / f"{NAME}.png"
    stats.save_figure(fig, path)
    return [path]
