"""The illustrative 4-state MDP of book §6.2.2 (Fig. 6.2): a safe move and a gamble.

**States.** Labels ``1 = s0`` (start), ``2 = sL``, ``3 = sR1``, ``4 = sR2``; the last three
are absorbing (every action stays, reward 0).

**Actions.** ``0 = left``, ``1 = right``.

**Dynamics and reward.** From ``s0``, left reaches ``sL`` with reward ``+0.1``; right
reaches ``sR1`` with probability ``0.9999`` and reward ``-1``, or ``sR2`` with probability
``0.0001`` and reward ``+20,000``. ``negate=True`` flips every reward's sign.

**Start state.** ``s0``.

**Episode end.** The book's illustration is one decision: use episodes of horizon 1.

The mean reward of right is ``1.0001`` (least squares prefers it) and its median ``-1``
(least absolute prefers left's ``0.1``); negated, the preferences swap.

**Source.** Sugiyama (2015), *Statistical Reinforcement Learning*, §6.2.2.
"""

from __future__ import annotations

import numpy as np

from statrl_drake.envs.tabular import TabularMDP

__all__ = ["gamble_mdp", "GAMBLE_P_JACKPOT", "GAMBLE_JACKPOT"]

GAMBLE_P_JACKPOT = 1e-4
GAMBLE_JACKPOT = 20_000.0


def gamble_mdp(negate: bool = False, gamma: float = 0.9) -> TabularMDP:
    """The 4-state MDP of Fig. 6.2 (``negate``: all rewards negated)."""
    p = np.zeros((4, 2, 4))
    p[0, 0, 1] = 1.0
    p[0, 1, 2], p[0, 1, 3] = 1.0 - GAMBLE_P_JACKPOT, GAMBLE_P_JACKPOT
    for s in (1, 2, 3):
        p[s, :, s] = 1.0
    r = np.zeros((4, 2, 4))
    r[0, 0, 1], r[0, 1, 2], r[0, 1, 3] = 0.1, -1.0, GAMBLE_JACKPOT
    sign = -1.0 if negate else 1.0
    initial = np.array([1.0, 0.0, 0.0, 0.0])
    return TabularMDP(
        p,
        sign * r,
        gamma,
        initial=initial,
        action_names=("left", "right"),
        name="gamble (negated)" if negate else "gamble",
    )
