"""Figure 10.4: M-PGPE (LSCDE / GP) and IW-PGPE, continuous chain walk, gaussian transitions.

§10.3.1. The book's reading: GP-based M-PGPE performs very well and LSCDE reasonably;
M-PGPE keeps improving while IW-PGPE stops after its budget.
Protocol: :mod:`statrl_drake.experiments._chain10`, shared with Figure 10.5.
"""

from __future__ import annotations

import functools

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

Config = _chain10.ReturnsConfig
run_trial = functools.partial(_chain10.run_trial, VARIANT)
summarize = functools.partial(_chain10.summarize, claims=CLAIMS)
plot = functools.partial(_chain10.plot, NAME, VARIANT)
