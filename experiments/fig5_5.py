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

Measured on the first 100 of the book's 1,000 runs (``statrl run fig5_5 --trials 100``,
root seed 0; about 2.6 CPU s a run at load average ~11). After the 7th round
"decreasing N" does not beat "fixed N". For AL the difference is -0.055 +- 0.057
(6.884 against 6.939; one-sided p = 0.83). For PL fixed N is ahead: -0.214 +- 0.078
(6.720 against 6.934). AL beats PL under decreasing N (+0.165 +- 0.082, p = 0.024, not
at the book's 1 %) but not under fixed N (+0.006 +- 0.052, p = 0.46).

Why, measured on the same runs:

- decreasing N is ahead while its batches are larger, and not when the book tests it. Its
  schedule front-loads the budget (13 episodes after 3 rounds, against 9). AL's
  decreasing - fixed difference per round is +0.47, +0.35, +0.27, +0.13, +0.12, +0.07,
  -0.06 (one-sided p < 0.001, 0.001, 0.003, 0.04, 0.05, 0.14, 0.83). PL's is +0.06, +0.49,
  +0.08, -0.07, -0.07, -0.09, -0.21.
- its one-episode rounds add nothing. Between rounds 6 and 7 (one episode under decreasing
  N, three under fixed N), the return changes by -0.006 +- 0.041 (AL) and -0.002 +-
  0.047 (PL) under decreasing N, against +0.123 +- 0.051 and +0.121 +- 0.052 under fixed
  N. One 10-step episode from a nearly greedy policy (PL's epsilon is 0.021 in round 7;
  AL's candidates average 0.16) barely moves the importance-weighted fit of 20 earlier
  episodes.
- both are near the ceiling by then. The optimal policy at the final epsilon (0.15 / 8)
  returns 7.155; the medians after round 7 are 7.05-7.10, and 24-40 % of the runs end
  with the optimal greedy action in every state. That leaves little room for any schedule
  to show.

So the book's reading holds for AL during learning (rounds 1-4 at 5 %) and goes at the
round it names. The book's own list ``{5, 5, 3, 3, 1, 1}`` also ends with two one-episode
rounds, so this is not an artefact of our seven-round reading of it
(:mod:`statrl_drake.experiments._ch5`). The 1,000 runs (about 45 CPU min here) would narrow the
round-7 differences to about +-0.02 (AL) and +-0.025 (PL).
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
