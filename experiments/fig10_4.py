"""Figure 10.4: M-PGPE (LSCDE / GP) and IW-PGPE, continuous chain walk, gaussian transitions.

§10.3.1. The book's reading: GP-based M-PGPE performs very well and LSCDE reasonably;
M-PGPE keeps improving while IW-PGPE stops after its budget.
Protocol: :mod:`statrl_drake.experiments._chain10`, shared with Figure 10.5.
"""

from __future__ import annotations

from statrl_drake.experiments import _chain10

NAME = "fig10_4"
REPRODUCES = (
    "Figure 10.4: M-PGPE (LSCDE / GP) vs IW-PGPE, continuous chain walk, gaussian transitions"
)
VARIANT = "gaussian"
CLAIMS = (
    ("m_pgpe_gp", "iw_pgpe", "M-PGPE(GP) ends above IW-PGPE"),
    ("m_pgpe_lscde", "iw_pgpe", "M-PGPE(LSCDE) ends above IW-PGPE"),
)

Config, run_trial, summarize, plot = _chain10.returns_figure(NAME, VARIANT, CLAIMS)
