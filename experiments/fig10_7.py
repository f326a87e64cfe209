"""Figure 10.7: IW-PGPE sampling schedules, continuous chain walk, bimodal transitions.

§10.3.1.3: Figure 10.6's protocol (:mod:`statrl_drake.experiments.fig10_6`) on the
bimodal variant, with the same reading in the book: the schedule matters a lot, and
gathering all k = 20 trajectories at once is best.
"""

from __future__ import annotations

from statrl_drake.experiments import _chain10

NAME = "fig10_7"
REPRODUCES = (
    "Figure 10.7: IW-PGPE sampling schedules k x 20/k, continuous chain walk, bimodal transitions"
)
VARIANT = "bimodal"

Config, run_trial, summarize, plot = _chain10.schedule_figure(NAME, VARIANT)
