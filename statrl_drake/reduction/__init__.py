"""Dimension reduction for transition-model estimation (book ch. 11).

- :class:`SCEReducer` — sufficient dimension reduction by minimising the least-squares
  squared-loss conditional entropy (§11.2, Tangkaratt, Xie & Sugiyama 2015);
- :class:`SMIReducer` — the same optimiser on least-squares mutual information (§11.2.3,
  LSDR of Suzuki & Sugiyama 2013);
- :class:`ReducedDensity` — a reducer followed by a conditional density estimator
  (SCE-LSCDE, SMI-eps-KDE, ...), itself usable as a transition model;
- :class:`SIRReducer` — sliced inverse regression (Li 1991), a classical outside baseline;
- :class:`FixedProjection` — a given subspace (the book's "True") or none;
- :func:`subspace_error` — the book's ``Error_DR``;
- :class:`SubspaceCriterion` — the criterion ``S(W)`` and its analytic gradient.

Reducers follow the estimator contract of :mod:`statrl_drake.density`: hyper-parameters in
``__init__``, ``fit(X, Y) -> self``, fitted attributes ending in ``_``, ``transform(X)``.
"""

from statrl_drake.reduction.composite import FixedProjection, ReducedDensity
from statrl_drake.reduction.criteria import SubspaceCriterion
from statrl_drake.reduction.grassmann import subspace_error
from statrl_drake.reduction.reducers import SCEReducer, SMIReducer
from statrl_drake.reduction.sir import SIRReducer

__all__ = [
    "FixedProjection",
    "ReducedDensity",
    "SCEReducer",
    "SIRReducer",
    "SMIReducer",
    "SubspaceCriterion",
    "subspace_error",
]
