"""Figure 3.4: the greedy policies of GGK, OGK, GLE and DW on the two-room grid world.

Same runs as :mod:`statrl_drake.experiments.fig3_3` (protocol in
:mod:`statrl_drake.experiments._ch3`). The figure draws the first data set's greedy action
in every state, red where it is not optimal; ``summary["optimal_fraction"]`` is the mean
fraction of states with an optimal action, ``optimal_policy_rate`` the fraction of data
sets whose policy is optimal everywhere. The book: only GGK's policy is optimal; OGK errs
along the partition (``x = 10, y = 2..9``), GLE and DW elsewhere.

Measured (``statrl run fig3_4``, 50 data sets): mean MSE of ``V-hat`` GGK 2.75e-3, OGK
6.3e-2, GLE 4.1e-3, DW 2.06e-2 (medians 2.3e-3, 6.0e-2, 2.7e-3, 1.8e-2). The book's one
data set: 1.03e-2, 1.19e-2, 4.73e-4, 5.00e-4. So GLE is 9x and DW 41x the book's, and
neither comes in below GGK. States with an optimal greedy action: GGK 92.2 %, OGK 80.1 %,
GLE 91.0 %, DW 90.2 %. No method is optimal everywhere on any data set. GGK beats OGK
(p = 4e-16) but neither GLE (p = 0.17) nor DW (p = 0.07).

Why, measured on the first 8 of these data sets (the same seeds; the stored MSEs are
reproduced exactly, about 20 CPU s a data set). Medians over the 8:

- the bases are not the limit. Fitting Q* by least squares over all 326 x 4 state-action
  pairs, in each basis's span, gives V-MSE GGK 5.3e-4, OGK 2.2e-3, GLE 4.1e-4, DW 8.7e-4.
  For GLE and DW that is the book's level. Those fits' greedy policies are optimal in
  98.8 %, 94.0 %, 99.7 % and 99.5 % of the states.
- nor is policy iteration. LSPI's MSE settles by its 5th iteration (GGK 1.8e-3, GLE 2.2e-3,
  DW 2.0e-2 there; 1.8e-3, 2.0e-3, 2.0e-2 at the 20th). Evaluating the optimal policy
  itself on the same data gives the same errors: GGK 1.8e-3, GLE 4.7e-3, DW 2.5e-2.
- it is the Bellman-residual evaluation, and for DW not the sampling either. The exact
  residual fit of Q of the optimal policy, from the model over all pairs weighted equally
  (no samples; 53 of 1,304 pairs are never visited by the random walks), gives GGK 1.9e-3,
  GLE 2.2e-3 (5x its projection), DW 1.8e-2 (20x). The fixed-point (LSTD-Q) evaluation
  does worse: 1.5e-2, 1.9e-2, 2.0e-2 exact, and under LSPI on the data (``estimator=
  "fixed_point"``) GLE 0.11 and DW 0.035.
- DW's extra error comes with the symmetric normalisation it is built on
  (``D^-1/2 W D^-1/2``). The 40 smoothest eigenvectors of the normalised Laplacian
  (``GraphLaplacianEigenbasis(normalized=True)``) give LSPI MSE 2.0e-2, like DW's, against
  2.0e-3 for the combinatorial Laplacian's. Without the zero at the goal
  (``TerminalMask``), GLE's LSPI MSE is 9.8e-2.

So the book's GLE and DW errors match what least-squares projections of Q* reach here. No
residual or fixed-point evaluation of this protocol reaches them. The maze layout is our
reconstruction (:func:`statrl_drake.envs.gridworld.two_room_grid`); the GGK width, and
how the book evaluated and treated the goal, are not given. Any of these could account
for the rest.
"""

from __future__ import annotations

import pathlib

import numpy as np
from statrl_drake.experiments import _ch3, fig3_3, stats

from statrl_drake.envs.gridworld import two_room_grid

NAME = "fig3_4"
REPRODUCES = "Figure 3.4: grid-world greedy policies of GGK, OGK, GLE, DW; optimal fractions"

Config = fig3_3.Config
run_trial = fig3_3.run_trial  # the same trials as Figure 3.3
summarize = fig3_3.summarize

_ARROWS = {0: (0.0, -1.0), 1: (0.0, 1.0), 2: (1.0, 0.0), 3: (-1.0, 0.0)}  # N S E W in (x, y)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    mdp = two_room_grid()
    mask = mdp.optimal_action_mask()
    methods = list(config.methods)
    fig, axes = plt.subplots(1, len(methods), figsize=(3.6 * len(methods), 3.6))
    xy = mdp.coordinates
    for ax, method in zip(np.atleast_1d(axes), methods, strict=True):
        greedy = np.asarray(trials[0]["methods"][method]["greedy"])
        good = mask[np.arange(mdp.n_states), greedy]
        d = np.array([_ARROWS[int(a)] for a in greedy])
        ax.set_xlim(0.5, mdp.shape[1] + 0.5)
        ax.set_ylim(mdp.shape[0] + 0.5, 0.5)
        ax.set_aspect("equal")
        _ch3.draw_walls(ax, mdp)
        for ok, color in ((True, "tab:blue"), (False, "tab:red")):
            sel = good == ok
            ax.quiver(
                xy[sel, 0] - 0.3 * d[sel, 0], xy[sel, 1] - 0.3 * d[sel, 1],
                d[sel, 0], -d[sel, 1], color=color, scale=28, width=0.006,
            )  # fmt: skip
        ax.set_title(
            f"{_ch3.METHOD_LABELS[method]}\noptimal in {good.mean():.1%} of states "
            f"(mean {summary['optimal_fraction'][method]:.1%})",
            fontsize=9,
        )
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    fig.suptitle(
        f"Greedy policies, data set 1 of {len(trials)} (red: not optimal); mean over all in "
        "brackets",
        fontsize=10,
    )
    return _ch3.save(fig, pathlib.Path(out_dir) / f"{NAME}.png")
