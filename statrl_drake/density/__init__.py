"""Conditional density estimators for transition models (book Part IV, ch. 10).

All follow the scikit-learn contract: ``__init__`` stores hyper-parameters, ``fit(X, Y)``
returns ``self``, fitted attributes end in ``_``; ``log_density``/``score_samples`` give
``log p-hat(y|x)``, ``score`` their mean (higher is better, as in scikit-learn),
``cde_error`` the held-out squared-loss error of Table 11.1 (lower is better; ``score``
used to return it) and ``sample(X, rng)`` draws ``y ~ p-hat(y|x)``.
``get_params``/``set_params`` and :func:`clone` follow ``sklearn.base``. A transition
model is an estimator with ``X = (s, a)`` and ``Y = s'``.
"""

from statrl_drake.density.base import ParamsMixin, clone
from statrl_drake.density.ensemble import BootstrapEnsemble
from statrl_drake.density.gp import GaussianProcessModel
from statrl_drake.density.kde import EpsNeighbourKDE
from statrl_drake.density.lscde import LSCDE

__all__ = [
    "LSCDE",
    "BootstrapEnsemble",
    "EpsNeighbourKDE",
    "GaussianProcessModel",
    "ParamsMixin",
    "clone",
]
