"""The one registry of conditional density estimators: name -> class, kept by the classes.

Each estimator registers itself where it is defined (``@register("lscde")`` above the
class), so nothing else keeps a list: :func:`make_estimator` builds any of them by name,
:data:`statrl_drake.io.CLASSES` takes the saveable ones from here, and the compliance tests
run on every registered class. :func:`registered` imports every module of
:mod:`statrl_drake.density` first, so the registry is complete whichever module was
imported before.

Examples
--------
>>> from statrl_drake.density import make_estimator
>>> model = make_estimator("lscde", n_centers=50, random_state=0)
>>> type(model).__name__, model.n_centers
('LSCDE', 50)
>>> registered()["gp"].__name__
'GaussianProcessModel'

"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Any, TypeVar

__all__ = ["make_estimator", "register", "registered"]

T = TypeVar("T", bound=type)

_ESTIMATORS: dict[str, type] = {}
_loaded = False


def register(name: str):
    """Class decorator: register an estimator class under ``name`` (lower case, unique).

    Raises
    ------
    ValueError
        ``name`` is taken by another class.
    """
    if not isinstance(name, str) or not name or name != name.lower():
        raise ValueError(f"an estimator's name must be a lower-case string, got {name!r}")

    def decorate(cls: T) -> T:
        other = _ESTIMATORS.get(name)
        if other is not None and other.__qualname__ != cls.__qualname__:
            raise ValueError(f"{name!r} is already {other.__module__}.{other.__qualname__}")
        _ESTIMATORS[name] = cls
        return cls

    return decorate


def registered() -> dict[str, type]:
    """Every registered estimator, ``name -> class`` (a copy), after importing every module
    of :mod:`statrl_drake.density` (an optional peer's own package is imported only by its
    ``fit``, so this needs nothing beyond the package's dependencies)."""
    global _loaded
    if not _loaded:
        package = importlib.import_module("statrl_drake.density")
        for info in pkgutil.iter_modules(package.__path__):
            importlib.import_module(f"statrl_drake.density.{info.name}")
        _loaded = True
    return dict(_ESTIMATORS)


def make_estimator(name: str, **params: Any):
    """A new, unfitted estimator of the class registered as ``name``, with ``params``.

    The name -> estimator factory of every experiment: ``"lscde"``, ``"eps_kde"``,
    ``"gp"``, ``"ensemble"``, ``"statsmodels_kde"`` and the meta-estimators
    ``"fit_on_subsample"`` and ``"in_units"`` (see :func:`registered`).

    Raises
    ------
    ValueError
        ``name`` is not registered (the message lists the names that are).
    TypeError
        A parameter the class does not take.
    """
    classes = registered()
    if name not in classes:
        raise ValueError(f"unknown estimator {name!r}; registered: {', '.join(sorted(classes))}")
    return classes[name](**params)
