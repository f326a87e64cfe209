"""Figure 5.5: active vs passive policy iteration on the 10-state chain walk (§5.2.2).

Sample-reuse policy iteration (nu by 5-fold IWCV) for 7 rounds of T = 10 step episodes,
epsilon-greedy improvement with epsilon = 0.15 / l, the initial policy greedy in
``Q-hat_0 = sum_b phi_b`` with epsilon 0.15. AL samples each round with the candidate of least
J among epsilon = 0.15 / l + {0, 0.15, 0.5, 0.85} (J averaged over 5 reward-free draws);
PL with the current policy. "Decreasing N": (5, 5, 3, 3, 3, 1, 1) episodes per round,
"fixed N": 3 per round (the book's six-number lists read as seven rounds, see
:mod:`statrl_drake.experiments._ch5`). Performance: the exact expected discounted return
(gamma 0.9) over 50 steps from the uniform start of the policy after each round; 1000
trials. The book's claims, tested here at its 1 % level with paired one-sided t-tests
after the 7th round: AL beats PL for both strategies; "decreasing N" beats "fixed N" for
both methods.
"""

from __future__ import annotations

import pathlib

from statrl_drake.experiments import _ch5

NAME = "fig5_5"
REPRODUCES = "Figure 5.5: active vs passive policy iteration, decreasing / fixed N, chain walk"

Config = _ch5.ChainPIConfig


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _ch5.chain_pi_trial(config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _ch5.summarize_pi(config, trials)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return _ch5.plot_pi(
        summary,
        f"Chain walk: AL (solid) vs PL (dotted), {len(trials)} trials",
        f"expected return (gamma 0.9, {config.test_horizon} steps)",
        pathlib.Path(out_dir) / f"{NAME}.png",
    )
