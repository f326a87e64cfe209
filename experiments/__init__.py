"""The registry of the book's experiments.

Each experiment is a module ``experiments/<name>.py`` that follows the protocol described in
:mod:`statrl_drake.runner` (``NAME``, ``REPRODUCES``, ``Config``, ``run_trial``, ``summarize``,
``plot`` and optionally ``artifacts``). :data:`EXPERIMENTS` lists the registered names in the
order ``statrl list`` shows them; :func:`load` imports one.

Besides the registered names, :func:`load` accepts

* a full dotted module path (``"mypackage.my_experiment"``), so an experiment that lives outside
  this package can be run without registering it, and
* names added with :func:`register` (used by the tests and by plug-ins).
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = [
    "EXPERIMENTS",
    "ExperimentNotAvailableError",
    "UnknownExperimentError",
    "load",
    "module_path",
    "names",
    "register",
    "unregister",
]

EXPERIMENTS: tuple[str, ...] = (
    "fig1_8",
    "ch2_lspi",
    "fig3_2",
    "fig3_3",
    "fig3_4",
    "fig3_6",
    "fig3_7",
    "fig3_8_9",
    "fig3_12",
    "fig3_13",
    "fig3_14",
    "fig3_15",
    "classic_lspi",
    "fig4_2",
    "fig4_3",
    "fig4_4",
    "fig4_5",
    "fig4_7",
    "fig4_11",
    "fig5_3",
    "fig5_4",
    "fig5_5",
    "fig5_7",
    "fig6_2",
    "fig6_5",
    "fig6_6",
    "fig6_6_camera",
    "fig6_6_outliers",
    "fig6_6_pendulum",
    "losses",
    "fig7_4",
    "fig7_9",
    "fig7_10",
    "fig7_11",
    "fig7_12",
    "fig7_13",
    "fig8_4",
    "fig8_5",
    "fig8_6_7",
    "table9_1",
    "fig9_2",
    "fig9_3",
    "fig9_4",
    "fig9_6",
    "fig9_9",
    "fig10_2",
    "fig10_3",
    "fig10_4",
    "fig10_5",
    "fig10_6",
    "fig10_7",
    "fig10_8",
    "fig10_9",
    "fig10_11",
    "fig10_12",
    "fig11_1",
    "fig11_2",
    "table11_1",
    "table11_2",
    "cde_panel",
    "planning_chain",
    "planning_reach",
    "pets_compare",
    "own_robot",
)
"""Names of the book's experiments, each a module ``experiments.<name>``."""

_EXTRA: dict[str, str] = {}
"""Names added by :func:`register`, mapped to their module paths."""


class UnknownExperimentError(LookupError):
    """Raised for a name that is neither registered nor a dotted module path."""


class ExperimentNotAvailableError(ImportError):
    """Raised for a registered experiment whose module does not exist (yet)."""


def names() -> tuple[str, ...]:
    """Every registered name: the book's experiments, then those added by :func:`register`."""
    return EXPERIMENTS + tuple(name for name in _EXTRA if name not in EXPERIMENTS)


def register(name: str, module: str) -> None:
    """Register an experiment module under a short name.

    Parameters
    ----------
    name : str
        The name ``statrl run`` and :func:`load` accept.
    module : str
        The importable module path, e.g. ``"mypackage.my_experiment"``.
    """
    if not name or not isinstance(name, str):
        raise ValueError(f"name must be a non-empty str, got {name!r}")
    if name in EXPERIMENTS:
        raise ValueError(f"name {name!r} is already a registered book experiment")
    _EXTRA[name] = module


def unregister(name: str) -> None:
    """Remove a name added by :func:`register` (no-op for an unknown name)."""
    _EXTRA.pop(name, None)


def module_path(name: str) -> str:
    """The module path a name resolves to.

    Raises
    ------
    UnknownExperimentError
        If ``name`` is not registered and is not a dotted module path.
    """
    if name in EXPERIMENTS:
        return f"{__name__}.{name}"
    if name in _EXTRA:
        return _EXTRA[name]
    if "." in name.strip("."):
        return name
    raise UnknownExperimentError(
        f"unknown experiment {name!r}; available: {', '.join(names()) or '(none)'}"
        " (or give a full dotted module path such as 'mypackage.my_experiment')"
    )


def load(name: str) -> ModuleType:
    """Import the experiment module registered as ``name``.

    Parameters
    ----------
    name : str
        A registered name (see :func:`names`) or a full dotted module path.

    Returns
    -------
    types.ModuleType
        The imported experiment module.

    Raises
    ------
    UnknownExperimentError
        If ``name`` is not registered and is not a dotted module path.
    ExperimentNotAvailableError
        If the module itself does not exist. An ``ImportError`` raised *inside* an existing
        module (a broken dependency) propagates unchanged, so it is not mistaken for this.
    """
    path = module_path(name)
    try:
        return importlib.import_module(path)
    except ModuleNotFoundError as error:
        missing = error.name
        if missing is not None and (path == missing or path.startswith(missing + ".")):
            raise ExperimentNotAvailableError(
                f"experiment {name!r} is registered but its module {path!r} does not exist",
                name=path,
            ) from error
        raise
