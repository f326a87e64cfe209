"""The experiment protocol: what an experiment module provides, its config, hash and checks.

An experiment is a module (``experiments/<name>.py``, registered in :mod:`experiments`) with

``NAME : str``
    The name ``statrl run`` takes, e.g. ``"fig1_8"``. Defaults to the module's last name.
``REPRODUCES : str``
    What it reproduces, shown by ``statrl list``: ``"Figure 1.8: values of the maze states"``.
``Config``
    A dataclass whose defaults are the book's full protocol. Its fields must be JSON values
    (numbers, strings, booleans, None, lists/tuples, dicts with str keys): they are written to
    ``config.json`` and hashed. It has a field ``n_trials`` (the number of trials the book
    averages over) and a method ``quick(self) -> Config`` returning a tiny version of itself that
    runs in seconds (used by ``--quick`` and by the smoke tests).
``run_trial(config, seed, progress=None) -> dict``
    One trial, a pure function of ``(config, seed)``: no global random state, no reading of
    files other trials write. ``seed`` is an int in ``[0, 2**32)`` (:mod:`statrl_drake.seeds`);
    make the trial's generators from it (``np.random.default_rng(seed)``, or
    ``np.random.SeedSequence(seed).spawn(k)`` for several independent streams; Drake's
    ``RandomGenerator(seed)`` accepts it as is). It must not read ``config.n_trials``: that
    field is left out of the config hash so that a run can be extended with more trials. The
    result must be a dict of JSON values; numpy arrays and scalars are converted to lists and
    Python numbers (:func:`to_json_value`). NaN and infinity are *rejected* with an error naming
    where they are (JSON cannot hold them, and writing them as strings would hide a broken
    trial): where a value is legitimately undefined, return ``None`` and say so in the
    experiment.

    The runner always calls it as ``run_trial(config, seed, progress=progress)``, with a
    callable ``progress(done: int, total: int) -> None`` by which the trial reports how far it
    is (e.g. after each policy update: ``progress(k + 1, n_updates)``); the runner shows the
    reports of the running trials beside its bar (``trial 3: 420/1000``), on every backend
    (serial, process pool, Ray). The callable is a no-op when nothing is shown and is cheap (at
    most one report per :data:`statrl_drake.runner.PROGRESS_INTERVAL` seconds leaves the
    trial, plus the first and the last, ``done >= total``), so call it as often as is natural.
    It must not change the result. Default it to ``None`` so the trial can also be called
    directly as ``run_trial(config, seed)``.
``summarize(config, trials) -> dict``
    The content of ``summary.json``: the numbers the book reports, under stable keys. ``trials``
    is the list of results of trials ``0 .. n_trials - 1``, in trial order, exactly as read back
    from ``trials.jsonl`` (so a fresh and a resumed run see the same values). The key ``"meta"``
    is reserved for the runner.
``plot(config, trials, summary, out_dir) -> list[pathlib.Path]``
    Writes the figure(s) (PNG, matplotlib's Agg backend) into ``out_dir`` and returns their
    paths. ``summary`` includes the runner's ``"meta"`` entry. The ``out_dir`` it is given
    is a fresh staging directory inside the run's directory: when ``plot`` returns, the
    runner moves every file written there to the same place in the run's directory with
    ``os.replace`` (:func:`statrl_drake.rundir.write_outputs`), and returns the moved paths;
    a ``plot`` that raises or is killed leaves the previous figures whole. So write only into
    ``out_dir`` and read nothing from it.
``artifacts(config, trials, summary, out_dir) -> list[pathlib.Path]`` (optional)
    Other outputs, e.g. a Meshcat HTML recording of a learned policy; staged like ``plot``'s.

The config hash is the SHA-256 of the canonical JSON of the experiment name and the config's
fields, ``n_trials`` excepted (:func:`config_hash`). The config is checked
(:func:`statrl_drake.configs.check_config`: every field a JSON value of its default's type,
finite, of its default's sign or in the range its ``Config`` declares in ``RANGES``,
``n_trials`` in ``[1, MAX_TRIALS]``: :class:`~statrl_drake.configs.ConfigError`) before a
run's directory is created, by :func:`statrl_drake.runner.run_trials` before any trial runs
and by :func:`statrl_drake.runs.load_run` on a stored config.

A rerun into a run directory resumes from its records only if they are this run's
(:func:`check_resume`): records written under a different config hash or root seed raise
:class:`ResumeMismatchError` naming the fields that differ. A stored ``config.json`` that
lacks a field the Config has gained since counts as having that field's default
(:func:`complete_config_fields`): if, so completed, it is this run's config, its trials are
kept (and restamped with this config's hash), so adding an option to an experiment keeps its
stored runs. A stored field the Config no longer has still refuses.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import pathlib
from collections.abc import Mapping
from types import ModuleType
from typing import Any

import numpy as np

from statrl_drake._files import dumps_json, loads_json
from statrl_drake.configs import apply_overrides, check_config
from statrl_drake.records import TRIALS_FILE
from statrl_drake.seeds import check_int, seed_of

__all__ = [
    "ExperimentProtocolError",
    "ResumeMismatchError",
    "check_resume",
    "complete_config_fields",
    "config_hash",
    "config_to_dict",
    "experiment_name",
    "fields_hash",
    "load_experiment",
    "make_config",
    "to_json_value",
]

REQUIRED = ("Config", "run_trial", "summarize", "plot")
"""What every experiment module defines."""

HASH_EXCLUDED = frozenset({"n_trials"})
"""Config fields left out of the config hash: a run may be extended with more trials."""


class ExperimentProtocolError(TypeError):
    """An experiment module lacks a part of the protocol (see this module's docstring)."""


class ResumeMismatchError(ValueError):
    """``trials.jsonl`` in ``out_dir`` was written by a run with another config or root seed."""


# --------------------------------------------------------------------------- JSON values


def to_json_value(value: Any, where: str = "result") -> Any:
    """Convert ``value`` to plain JSON values, rejecting what JSON cannot hold honestly.

    Parameters
    ----------
    value : object
        Nested dicts (str keys), lists, tuples, numpy arrays and scalars, numbers, strings,
        booleans and None.
    where : str
        How ``value`` is named in error messages; nested items extend it (``result['x'][3]``).

    Returns
    -------
    object
        The same structure with tuples and arrays as lists and numpy scalars as Python ones.

    Raises
    ------
    ValueError
        For NaN or infinity, naming where it is.
    TypeError
        For a non-str dict key or a value of another type.
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.ndarray | np.generic):
        return to_json_value(value.tolist(), where)
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(
                f"{where} is {value!r}: JSON cannot hold NaN or infinity; return None where a "
                "value is undefined (and document it), or fix the computation"
            )
        return float(value)
    if isinstance(value, Mapping):
        return {
            _json_key(key, where): to_json_value(v, f"{where}[{key!r}]") for key, v in value.items()
        }
    if isinstance(value, list | tuple):
        return [to_json_value(item, f"{where}[{i}]") for i, item in enumerate(value)]
    raise TypeError(
        f"{where} has type {type(value).__name__}; expected a JSON value (dict, list, tuple, "
        "numpy array or scalar, number, str, bool or None)"
    )


def _json_key(key: Any, where: str) -> str:
    if not isinstance(key, str):
        raise TypeError(f"{where} has key {key!r} of type {type(key).__name__}; JSON keys are str")
    return key


# --------------------------------------------------------------------------- configs


def config_to_dict(config: Any) -> dict:
    """The fields of a dataclass config as plain JSON values.

    Raises
    ------
    TypeError
        If ``config`` is not a dataclass instance or a field is not a JSON value.
    """
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise TypeError(f"config must be a dataclass instance, got {type(config).__name__}")
    return to_json_value(dataclasses.asdict(config), "config")


def config_hash(name: str, config: Any) -> str:
    """SHA-256 (first 16 hex digits) of the experiment name and config, ``n_trials`` excepted."""
    return fields_hash(name, config_to_dict(config))


def fields_hash(name: str, fields: Mapping[str, Any]) -> str:
    """:func:`config_hash` of a config's fields as stored in ``config.json``."""
    fields = {k: v for k, v in fields.items() if k not in HASH_EXCLUDED}
    text = dumps_json({"experiment": name, "config": fields}, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def complete_config_fields(stored: Mapping[str, Any], config_class: type) -> dict:
    """Stored config fields with every field ``config_class`` has gained since given its
    default (as JSON values), so that adding an option to an experiment keeps its stored
    runs. Fields without a default stay missing; stored fields the class no longer has
    are kept (the config then differs)."""
    completed = dict(stored)
    for f in dataclasses.fields(config_class):
        if f.name in completed:
            continue
        if f.default is not dataclasses.MISSING:
            completed[f.name] = to_json_value(f.default, f.name)
        elif f.default_factory is not dataclasses.MISSING:
            completed[f.name] = to_json_value(f.default_factory(), f.name)
    return completed


# --------------------------------------------------------------------------- experiment modules


def load_experiment(module_or_name: ModuleType | str) -> ModuleType:
    """The experiment module for a module or a name (see :func:`statrl_drake.experiments.load`).

    Raises
    ------
    ExperimentProtocolError
        If the module lacks a part of the protocol (``Config``, ``run_trial``, ``summarize``,
        ``plot``).
    """
    if isinstance(module_or_name, str):
        from statrl_drake import (
            experiments,  # the registry; imported here so the runner works without it
        )

        module = experiments.load(module_or_name)
    elif isinstance(module_or_name, ModuleType):
        module = module_or_name
    else:
        raise TypeError(
            f"module_or_name must be a module or a str, got {type(module_or_name).__name__}"
        )
    missing = [attr for attr in REQUIRED if not hasattr(module, attr)]
    if missing:
        raise ExperimentProtocolError(
            f"experiment module {module.__name__} lacks {', '.join(missing)}; see the protocol "
            "in statrl_drake.protocol"
        )
    return module


def experiment_name(module: ModuleType) -> str:
    """The experiment's ``NAME``, or its module's last name."""
    return str(getattr(module, "NAME", module.__name__.rsplit(".", 1)[-1]))


def make_config(
    module: ModuleType,
    config: Any,
    quick: bool,
    n_trials: int | None,
    overrides: dict[str, Any] | None = None,
) -> Any:
    """The checked config of a run: ``config`` (default ``module.Config()``), made quick,
    then ``overrides`` applied, then ``n_trials`` set, in that order.

    Raises
    ------
    TypeError
        If ``config`` is not a ``module.Config`` or the Config has no ``n_trials`` field.
    ExperimentProtocolError
        For ``quick`` when the Config has no ``quick()`` method.
    statrl_drake.configs.ConfigError
        If a field is out of its range or not a JSON value.
    """
    config = module.Config() if config is None else config
    if not isinstance(config, module.Config):
        raise TypeError(f"config must be a {module.__name__}.Config, got {type(config).__name__}")
    if quick:
        if not callable(getattr(config, "quick", None)):
            raise ExperimentProtocolError(f"{module.__name__}.Config has no quick() method")
        config = config.quick()
    if overrides:
        config = apply_overrides(config, overrides)
    if n_trials is not None:
        check_int("n_trials", n_trials, minimum=1)
        if not hasattr(config, "n_trials"):
            raise TypeError(f"{module.__name__}.Config has no n_trials field to set")
        config = dataclasses.replace(config, n_trials=int(n_trials))
    if not hasattr(config, "n_trials"):
        raise TypeError(f"{module.__name__}.Config has no n_trials field; pass n_trials")
    check_config(config)  # the check load_run and run_trials make too
    return config


# --------------------------------------------------------------------------- resuming


def check_resume(
    records: dict[int, dict],
    digest: str,
    seeds: list[int],
    config_path: pathlib.Path,
    config: dict,
    root_seed: int,
    equivalent: str | None = None,
    config_class: type | None = None,
) -> dict[int, dict]:
    """The records of this run's trials, after checking they were written by this run.

    Parameters
    ----------
    records : dict of int to dict
        The records read from the run directory's ``trials.jsonl``.
    digest : str
        This run's config hash.
    seeds : list of int
        This run's trial seeds; records beyond them are checked and left out.
    config_path : pathlib.Path
        The run directory's ``config.json``, read to name the fields that differ.
    config : dict
        This run's config fields.
    root_seed : int
        This run's root seed.
    equivalent : str, optional
        The hash of a stored config which, completed with the defaults of the fields added
        since, is this run's: records under it count as this run's.
    config_class : type, optional
        The experiment's Config, to complete the stored fields when naming differences.

    Raises
    ------
    ResumeMismatchError
        If a record was written under another config hash or another root seed.
    """
    for index, record in sorted(records.items()):
        if record["config_hash"] not in (digest, equivalent):
            diff = _config_diff(config_path, config, config_class)
            raise ResumeMismatchError(
                f"{config_path.parent / TRIALS_FILE} holds trials of another config (hash "
                f"{record['config_hash']}, this run's is {digest}){diff}; "
                "rerun with fresh=True (--fresh) to discard them, or choose another out_dir"
            )
        expected = seeds[index] if index < len(seeds) else seed_of(root_seed, index)
        if record["seed"] != expected:
            raise ResumeMismatchError(
                f"{config_path.parent / TRIALS_FILE} trial {index} has seed {record['seed']}, "
                f"but root_seed={root_seed} gives {expected}: it was written with another root "
                "seed; rerun with fresh=True (--fresh) or choose another out_dir"
            )
    return {index: record for index, record in records.items() if index < len(seeds)}


def stored_fields(config_path: pathlib.Path) -> dict | None:
    """The config fields of a previous run's ``config.json``; None if it is unreadable."""
    try:
        fields = loads_json(config_path.read_bytes())["config"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return fields if isinstance(fields, dict) else None


def equivalent_hash(
    config_path: pathlib.Path, name: str, digest: str, config_class: type
) -> str | None:
    """The hash the trials of the stored config carry, if that config lacks only fields
    added since and, completed with their defaults, is this run's config (hash ``digest``)."""
    stored = stored_fields(config_path)
    if stored is None:
        return None
    try:
        completed = complete_config_fields(stored, config_class)
        if completed == stored or fields_hash(name, completed) != digest:
            return None
        return fields_hash(name, stored)
    except (TypeError, ValueError):
        return None


def _config_diff(config_path: pathlib.Path, config: dict, config_class: type | None = None) -> str:
    """``"; fields differ: a: 1 -> 2"`` from the previous ``config.json``, if readable; a
    field it lacks counts as ``config_class``'s default."""
    old = stored_fields(config_path)
    if old is None:
        return ""
    if config_class is not None:
        old = complete_config_fields(old, config_class)
    keys = sorted((set(old) | set(config)) - HASH_EXCLUDED)
    diffs = [
        f"{k}: {old.get(k)!r} -> {config.get(k)!r}" for k in keys if old.get(k) != config.get(k)
    ]
    return "; fields differ: " + ", ".join(diffs) if diffs else ""
