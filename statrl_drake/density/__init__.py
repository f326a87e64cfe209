"""Conditional density estimators for transition models (book Part IV, ch. 10).

All follow the scikit-learn contract: ``__init__`` stores hyper-parameters, ``fit(X, Y)``
returns ``self``, fitted attributes end in ``_``; ``log_density``/``score_samples`` give
``log p-hat(y|x)``, ``score`` their mean (higher is better, as in scikit-learn),
``cde_error`` the held-out squared-loss error of Table 11.1 (lower is better; ``score``
used to return it) and ``sample(X, rng)`` draws ``y ~ p-hat(y|x)``; a cross-validated
fit keeps its held-out losses in ``cv_losses_`` (lower is better).
``get_params``/``set_params`` and :func:`clone` follow ``sklearn.base``. A transition
model is an estimator with ``X = (s, a)`` and ``Y = s'``.

Every estimator registers itself under a name (:mod:`statrl_drake.density.registry`):
:func:`make_estimator` builds one by name, and saving (:mod:`statrl_drake.io`) and the
compliance tests take the list from there. :class:`FitOnSubsample` and :class:`InUnits`
are meta-estimators (a subsample, other units) that :func:`clone` handles like any other.
The shared input checks are in :mod:`statrl_drake.density.validation`, the Gaussian kernel
and mixture arithmetic in :mod:`statrl_drake.density.kernels`.
"""

from statrl_drake.density.base import ParamsMixin, clone
from statrl_drake.density.ensemble import BootstrapEnsemble
from statrl_drake.density.gp import GaussianProcessModel
from statrl_drake.density.kde import EpsNeighbourKDE
from statrl_drake.density.lscde import LSCDE
from statrl_drake.density.registry import make_estimator, register, registered
from statrl_drake.density.wrappers import FitOnSubsample, InUnits, innermost

__all__ = [
    "LSCDE",
    "BootstrapEnsemble",
    "EpsNeighbourKDE",
    "FitOnSubsample",
    "GaussianProcessModel",
    "InUnits",
    "ParamsMixin",
    "clone",
    "innermost",
    "make_estimator",
    "register",
    "registered",
]
