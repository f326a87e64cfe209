"""Figure 10.2: the gaussian transition of the continuous chain walk, estimated by LSCDE and GP.

§10.3.1.2. Both models are fitted to the budget of 20 random trajectories; the figure shows
p(s' | s, a) at a fixed action for the true dynamics and both estimates, and the summary the
mean held-out log-density of each on fresh transitions (higher is better).
Protocol: :func:`statrl_drake.experiments._chain10.density_trial`, shared with Figure 10.3.
"""

from __future__ import annotations

from statrl_drake.experiments import _chain10

NAME = "fig10_2"
REPRODUCES = "Figure 10.2: gaussian chain-walk transition vs its LSCDE and GP estimates"
VARIANT = "gaussian"

Config, run_trial, summarize, plot = _chain10.density_figure(NAME, VARIANT)
