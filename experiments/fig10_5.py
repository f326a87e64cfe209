"""Figure 10.5: M-PGPE (LSCDE / GP) and IW-PGPE, continuous chain walk, bimodal transitions.

§10.3.1: Figure 10.4's protocol on the bimodal variant. The book's reading: GP fails on the
bimodal dynamics while LSCDE does well; M-PGPE keeps improving while IW-PGPE stops after
its budget.
"""

from __future__ import annotations

import functools

from statrl_drake.experiments import _chain10

NAME = "fig10_5"
REPRODUCES = (
    "Figure 10.5: M-PGPE (LSCDE / GP) vs IW-PGPE, continuous chain walk, bimodal transitions"
)
VARIANT = "bimodal"
CLAIMS = (
    ("m_pgpe_lscde", "m_pgpe_gp", "M-PGPE(LSCDE) ends above M-PGPE(GP) on bimodal dynamics"),
    ("m_pgpe_lscde", "iw_pgpe", "M-PGPE(LSCDE) ends above IW-PGPE"),
)

Config = _chain10.ReturnsConfig
run_trial = functools.partial(_chain10.run_trial, VARIANT)
summarize = functools.partial(_chain10.summarize, claims=CLAIMS)
plot = functools.partial(_chain10.plot, NAME, VARIANT)
