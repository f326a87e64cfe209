"""The scikit-learn estimator protocol without scikit-learn: parameters and cloning.

:class:`ParamsMixin` gives an estimator whose ``__init__`` only stores its arguments under
their own names ``get_params`` / ``set_params`` (nested ``"estimator__lam"`` keys included)
and ``__sklearn_clone__``, so :func:`clone` here and ``sklearn.base.clone`` (scikit-learn
1.3 and later) both make a fresh, unfitted copy with the same hyper-parameters.

:func:`clone` follows ``sklearn.base.clone``: each parameter that is itself an estimator is
cloned, every other parameter is deep-copied (a ``numpy.random.Generator`` passed as
``random_state`` is copied with its state, so the clone draws what the original would
have drawn from that point), and the fitted attributes (names ending in ``_``) are left
behind. An object without ``get_params`` is refused unless ``safe=False``, which deep-copies
it instead (fitted state and all): that is the way to copy an arbitrary user model, e.g. a
transition model with only ``fit`` and ``sample``.
"""

from __future__ import annotations

import copy
import inspect
import warnings
from typing import Any, TypeVar

import numpy as np

__all__ = ["DensityMixin", "ParamsMixin", "clone"]

T = TypeVar("T")


class ParamsMixin:
    """``get_params``, ``set_params`` and ``__sklearn_clone__`` from the ``__init__`` signature.

    The parameters are the names of ``__init__``'s arguments; each must be stored as an
    attribute of the same name, unchanged (validation happens in ``fit``).
    """

    @classmethod
    def _param_names(cls) -> list[str]:
        params = inspect.signature(cls.__init__).parameters.values()
        for p in params:
            if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                raise TypeError(f"{cls.__name__}.__init__ must not take *args or **kwargs")
        return sorted(p.name for p in params if p.name != "self")

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The hyper-parameters, by name (scikit-learn's ``get_params``).

        Parameters
        ----------
        deep : bool
            Also list the parameters of parameters that are estimators, as
            ``"<name>__<parameter>"``.

        Returns
        -------
        dict
        """
        out = {}
        for name in self._param_names():
            value = getattr(self, name)
            if deep and hasattr(value, "get_params") and not isinstance(value, type):
                out.update((f"{name}__{k}", v) for k, v in value.get_params(deep=True).items())
            out[name] = value
        return out

    def set_params(self, **params):
        """Set hyper-parameters by name (``"<name>__<parameter>"`` for nested ones).

        Returns ``self``. A name that is not a parameter raises ``ValueError`` listing the
        valid ones. Fitted attributes are not touched: refit after changing parameters.
        """
        if not params:
            return self
        valid = self.get_params(deep=True)
        nested: dict[str, dict[str, Any]] = {}
        for key, value in params.items():
            name, _, sub = key.partition("__")
            if name not in valid:
                raise ValueError(
                    f"{key!r} is not a parameter of {type(self).__name__}; "
                    f"valid parameters: {sorted(self._param_names())}"
                )
            if sub:
                nested.setdefault(name, {})[sub] = value
            else:
                setattr(self, name, value)
                valid[name] = value
        for name, sub_params in nested.items():
            inner = valid[name]
            if not hasattr(inner, "set_params"):
                raise ValueError(
                    f"{name!r} of {type(self).__name__} is {type(inner).__name__}, "
                    f"which has no parameters to set ({sorted(sub_params)})"
                )
            inner.set_params(**sub_params)
        return self

    def __sklearn_clone__(self):
        return clone(self)


class DensityMixin(ParamsMixin):
    """:class:`ParamsMixin` plus scikit-learn's ``score`` for a conditional density model
    with ``log_density(X, Y)``."""

    def score(self, X, Y) -> float:
        """Mean log-likelihood ``mean_i log p-hat(y_i | x_i)`` of held-out pairs (higher is
        better), as ``score`` of scikit-learn's density estimators.

        ``score`` used to return the squared-loss error of Table 11.1 (lower is better); that
        number is now ``cde_error``.
        """
        return float(np.mean(self.log_density(X, Y)))

    @property
    def cv_scores_(self):
        """Deprecated name of ``cv_losses_``: the held-out losses of cross-validation (lower
        is better, unlike :meth:`score`)."""
        if "cv_losses_" not in vars(self):
            raise AttributeError(f"{type(self).__name__} has no cv_losses_ (not fitted?)")
        warnings.warn(
            "cv_scores_ is renamed cv_losses_: it holds losses (lower is better)",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.cv_losses_


def clone(estimator: T, *, safe: bool = True) -> T:
    """A new unfitted estimator with the same hyper-parameters (``sklearn.base.clone``).

    Parameters
    ----------
    estimator
        An estimator with ``get_params``, or a list/tuple/set of them.
    safe : bool
        ``False``: an object without ``get_params`` is deep-copied instead of refused.

    Returns
    -------
    The clone: ``type(estimator)(**params)`` with estimator parameters cloned and the
    others deep-copied; never the same object, never fitted.

    Raises
    ------
    TypeError
        ``estimator`` has no ``get_params`` (and ``safe`` is true), or is a class.
    """
    if isinstance(estimator, (list, tuple, set, frozenset)):
        return type(estimator)(clone(e, safe=safe) for e in estimator)
    if isinstance(estimator, type) or not hasattr(estimator, "get_params"):
        if not safe:
            return copy.deepcopy(estimator)
        what = "a class" if isinstance(estimator, type) else type(estimator).__name__
        raise TypeError(
            f"cannot clone {estimator!r} ({what}): it has no get_params method; "
            "pass safe=False to deep-copy it instead"
        )
    params = {
        name: clone(value, safe=False) for name, value in estimator.get_params(deep=False).items()
    }
    new = type(estimator)(**params)
    for name, value in params.items():
        if getattr(new, name, None) is not value:
            raise RuntimeError(
                f"cannot clone {type(estimator).__name__}: its __init__ does not store "
                f"{name!r} unchanged"
            )
    return new
