"""Figure 10.6: IW-PGPE sampling schedules, continuous chain walk, gaussian transitions.

§10.3.1.3. The budget of 20 real trajectories is gathered k at a time, 20 / k times, and
after every batch the prior makes 100 importance-weighted PGPE-OB updates on all the
trajectories so far. The book's reading: the schedule matters a lot, and gathering all
k = 20 at once is best. Protocol: :mod:`statrl_drake.experiments._chain10` (``ScheduleConfig``),
shared with Figure 10.7.
"""

from __future__ import annotations

from statrl_drake.experiments import _chain10

NAME = "fig10_6"
REPRODUCES = (
    "Figure 10.6: IW-PGPE sampling schedules k x 20/k, continuous chain walk, gaussian transitions"
)
VARIANT = "gaussian"

Config, run_trial, summarize, plot = _chain10.schedule_figure(NAME, VARIANT)
