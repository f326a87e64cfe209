"""Part II of the book: policy iteration with value-function approximation."""

from statrl_drake.value.active import (
    ActivePIResult,
    JResult,
    active_policy_iteration,
    estimate_j,
)
from statrl_drake.value.iteration import PolicyIterationResult, lapi, policy_iteration
from statrl_drake.value.lspi import (
    BellmanDesign,
    LSPIFit,
    bellman_design,
    fit_q,
    improve,
    solve_q,
)
from statrl_drake.value.model_selection import CrossValidation, CVResult, cross_validate
from statrl_drake.value.robust import LOSSES, LossProgramError, RobustFit, solve_loss
from statrl_drake.value.sample_reuse import (
    NU_GRID,
    IWCVResult,
    ReuseStore,
    SRPIResult,
    generalization_error,
    importance_weighted_cv,
    srpi,
)
from statrl_drake.value.solvers import IllConditionedWarning

__all__ = [
    "ActivePIResult",
    "JResult",
    "active_policy_iteration",
    "estimate_j",
    "LOSSES",
    "LossProgramError",
    "RobustFit",
    "lapi",
    "solve_loss",
    "NU_GRID",
    "BellmanDesign",
    "CVResult",
    "CrossValidation",
    "IWCVResult",
    "IllConditionedWarning",
    "LSPIFit",
    "PolicyIterationResult",
    "ReuseStore",
    "SRPIResult",
    "bellman_design",
    "cross_validate",
    "fit_q",
    "generalization_error",
    "importance_weighted_cv",
    "improve",
    "policy_iteration",
    "solve_q",
    "srpi",
]
