"""Part III of the book: policy search (ch. 7-9).

- :mod:`~statrl_drake.search.reinforce`: REINFORCE with the optimal baseline, on- and
  off-policy (§7.2, §9.3.3), and the gradient-ascent driver :func:`reinforce`;
- :mod:`~statrl_drake.search.natural`: natural policy gradients and Fisher estimators (§7.3);
- :mod:`~statrl_drake.search.pgpe`: PGPE, PGPE-OB and IW-PGPE-OB (ch. 9);
- :mod:`~statrl_drake.search.rwr`: RWR and its sample-reuse variants, RRR (ch. 8);
- :mod:`~statrl_drake.search.common`: result types and step rules the drivers share.
"""

from statrl_drake.search.common import (
    DEVIATION_RESET,
    GradientEstimate,
    ReuseWindow,
    SearchResult,
    ascent_step,
    reset_nonpositive,
)
from statrl_drake.search.natural import (
    NaturalGradientEstimate,
    fisher_information,
    natural_direction,
    natural_gradient,
)
from statrl_drake.search.pgpe import iw_pgpe_schedule, pgpe, pgpe_gradient
from statrl_drake.search.reinforce import (
    optimal_baseline,
    reinforce,
    reinforce_gradient,
    step_scores,
)
from statrl_drake.search.rwr import IndependentPolicies, choose_nu, rwr, rwr_update

__all__ = [
    "DEVIATION_RESET",
    "GradientEstimate",
    "IndependentPolicies",
    "NaturalGradientEstimate",
    "ReuseWindow",
    "SearchResult",
    "ascent_step",
    "choose_nu",
    "fisher_information",
    "natural_direction",
    "natural_gradient",
    "optimal_baseline",
    "iw_pgpe_schedule",
    "pgpe",
    "pgpe_gradient",
    "reinforce",
    "reinforce_gradient",
    "reset_nonpositive",
    "rwr",
    "rwr_update",
    "step_scores",
]
