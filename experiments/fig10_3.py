"""Figure 10.3: the bimodal transition of the continuous chain walk, estimated by LSCDE and GP.

§10.3.1.2: Figure 10.2's protocol (:mod:`statrl_drake.experiments.fig10_2`) on the
bimodal variant, where the GP's single Gaussian cannot follow the two modes.
"""

from __future__ import annotations

from statrl_drake.experiments import _chain10

NAME = "fig10_3"
REPRODUCES = "Figure 10.3: bimodal chain-walk transition vs its LSCDE and GP estimates"
VARIANT = "bimodal"

Config, run_trial, summarize, plot = _chain10.density_figure(NAME, VARIANT)
