"""Fig. 6.6's comparison where LSPI does learn: the Drake swing-up pendulum (not in the book).

On this package's acrobot neither LSPI nor LAPI moves far from the random policy (see
``fig6_6`` and ``fig6_6_outliers``), so the chapter's claim about outliers cannot show there.
This experiment runs ``fig6_6``'s protocol — LSPI against LAPI, noise-free rewards against the
book's outliers (Laplacian, mean 0, standard deviation 2, on a reward with probability 0.1),
paired t-tests at 5 % — on the swing-up inverted pendulum of §4.5.1 instead, where LSPI with
the book's 16 kernels learns (``classic_lspi``): 10 training episodes of 100 steps a round, 20
test episodes of 100 steps, ``gamma = 0.95``, 10 rounds. The soft-max temperature is ``tau =
1 / l`` (``temperature="inverse"``): with §4.5.1's ``tau = l`` the policies grow more random
every round and the gains fall back after one or two rounds (``classic_lspi``'s docstring),
and the acrobot's ``eta = 10 - l + 1`` is meant for its reward scale. The rewards are the
pendulum's, ``cos`` of the angle from upright (between -1 and 1 a step), so the book's outliers
of standard deviation 2 are large against them: a hard test of the claim. ``--set
task=mountain_car`` runs the mountain car of §4.5.2 with its kernels.

Besides ``fig6_6``'s claims, the summary tests the outliers' effect on each method: Welch's
t-test of the noise-free runs against the noisy ones (different seeds), on the final return
and on each run's mean return over the ten updated policies (``laplacian_lowers_lspi``,
``..._over_rounds``; less noisy than the last round alone).

Cost: 11 x (10 x 100 + 20 x 100) simulated steps per method and reward model, and LAPI's
linear programs of 1,000 rows by 48 columns: about 31 s a run (``statrl run
fig6_6_pendulum``: the 50 runs in 27 min on one core shared with two other jobs).

Measured (``statrl run fig6_6_pendulum``, 50 runs; mean (standard error) of the test sum of
rewards over 100 steps, between -100 hanging and +100 upright; round 1 is the random policy):

=============  ======  ============  ============  ============  ============  ============
rewards        method  round 1       round 3       round 6       round 10      final
=============  ======  ============  ============  ============  ============  ============
noise-free     LSPI    -30.3 (1.1)    -7.5 (1.4)    -2.8 (2.1)   -13.8 (3.8)   -11.0 (3.4)
noise-free     LAPI    -30.3 (1.1)   -16.5 (2.3)   -11.5 (3.2)   -32.0 (4.1)   -25.8 (4.0)
outliers       LSPI    -30.2 (1.1)   -13.2 (2.3)    -5.3 (2.9)   -12.5 (3.5)   -25.8 (4.7)
outliers       LAPI    -30.2 (1.1)   -14.1 (2.6)    -7.2 (2.5)   -19.6 (4.0)   -22.9 (4.1)
=============  ======  ============  ============  ============  ============  ============

The outliers hurt LSPI, as the chapter says: its mean over the updated policies falls from
-6.4 to -12.0 (by 5.6, se 1.3, p = 1e-5) and its final policy from -11.0 to -25.8 (p = 0.006),
so with outliers LSPI's final policy is no longer significantly better than the random one
(+4.4, p = 0.17; noise-free +19.3, p < 1e-6). LAPI is unaffected by them, as the chapter
says (mean over updated policies -16.0 noise-free, -14.2 with outliers; final -25.8 and
-22.9). But LAPI is worse than LSPI without outliers (final -14.8, se 4.8, two-sided p =
0.004; mean over the updated policies -9.7, se 1.4), so with outliers it ends only comparable
to LSPI (+2.9, se 5.5, p = 0.30) rather than above it, and its own gain over the random policy
is not significant either (+7.2, p = 0.051). LAPI's first update is as good as LSPI's
(round 2: -6.4 against -7.8 without outliers); the gap opens from the third round on, as the
policies grow greedier, and why was not investigated further. Both methods fall back in the
last rounds, when ``tau = 1 / l`` makes the policies nearly greedy.

The mountain car (``statrl run fig6_6_pendulum --set task=mountain_car``, 50 runs, 5 min with
``--workers 2``; reward 1 a step at the goal, -0.01 elsewhere) shows the same pattern. The
outliers lower LSPI's mean over the updated policies from 29.9 to 23.7 (by 6.2, se 1.5, p <
1e-4; final 24.8 -> 21.2, p = 0.25) and leave LAPI's unchanged (9.1 and 10.6), but LAPI is far
below LSPI in both reward models (over the updated policies -20.8 without outliers, -13.1
with them; final 13.3 against 24.8 without, 13.5 against 21.2 with).
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

from statrl_drake.experiments import fig6_6

NAME = "fig6_6_pendulum"
REPRODUCES = (
    "Fig. 6.6 variant (§6.3 on §4.5.1's task, not in the book): LSPI vs LAPI with and without "
    "the book's reward outliers on the Drake swing-up pendulum, where LSPI learns"
)


@dataclass
class Config(fig6_6.Config):
    """Fig. 6.6's protocol on the pendulum (the sizes of §4.5.1)."""

    n_episodes: int = 10
    """Training episodes per round (§4.5.1)."""
    horizon: int = 100
    """Training episode length (§4.5.1)."""
    test_episodes: int = 20
    """Test episodes per evaluated policy."""
    test_horizon: int = 100
    """Test episode length."""
    task: str = "pendulum"
    """``"pendulum"`` or ``"mountain_car"`` (their kernels of §4.5)."""
    temperature: str = "inverse"
    """``tau = 1 / l`` (see the module docstring); ``"book"`` for the acrobot's schedule."""


# fig6_6's trial, summary (with its claims) and recordings, on this Config.
run_trial = fig6_6.run_trial
summarize = fig6_6.summarize
artifacts = fig6_6.artifacts
record = fig6_6.record


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = "Fig. 6.6 protocol"
    return [fig6_6.plot_curves(summary, pathlib.Path(out_dir) / f"{NAME}.png", title)]
