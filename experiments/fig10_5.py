"""Figure 10.5: M-PGPE (LSCDE / GP) and IW-PGPE, continuous chain walk, bimodal transitions.

§10.3.1: Figure 10.4's protocol on the bimodal variant. The book's reading: GP fails on the
bimodal dynamics while LSCDE does well; M-PGPE keeps improving while IW-PGPE stops after
its budget.
"""

from __future__ import annotations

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

Config, run_trial, summarize, plot = _chain10.returns_figure(NAME, VARIANT, CLAIMS)
