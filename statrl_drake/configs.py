"""An experiment's ``Config``, checked: the one check the CLI, the runner and ``load_run`` use.

:func:`check_config` reads what a field may hold from the field itself and from the
``Config``'s declarations, so that ``--set horizon=0`` is refused when it is parsed, a
``config.json`` with ``n_trials: "two"`` when it is read, and neither reaches a trial.

From the field's default (no declaration needed)
    *Type*: a field whose default is a bool holds a bool; an int, an int; a float, a
    number (an int is taken as a float); a str, a str; a tuple or list, a tuple or list whose
    items are checked the same way against the default's items (numbers if the default
    holds floats, ints if it holds only ints, ...), and which may not be empty if the default
    is not. A field whose default is None or a dict holds any JSON value.
    *Finiteness*: no NaN or infinity anywhere.
    *Sign*: a number whose default is positive, or an int whose default is 0, may not be
    negative (a count, a size, a scale, a probability, a standard deviation). A float whose
    default is 0.0 or negative has no sign.
``n_trials``
    An int in ``[1, MAX_TRIALS]``, for every experiment.
``RANGES`` (declared once, on the ``Config``)
    A class attribute mapping field names to the values they may hold, replacing the sign
    rule; for a tuple or list field it applies to every number (or string) inside::

        @dataclass
        class Config:
            RANGES = {"horizon": ">= 1", "gamma": "(0, 1]", "nus": "[0, 1]",
                      "sigma": "> 0", "pitch_axis_sign": "any", "solver": ("lspi", "lapi")}
            n_trials: int = 10
            horizon: int = 10
            ...

    An interval is ``"[a, b]"``, ``"(a, b]"``, ``"[a, b)"`` or ``"(a, b)"`` (``inf`` and
    ``-inf`` allowed), or one side of one: ``">= a"``, ``"> a"``, ``"<= b"``, ``"< b"``;
    ``"any"`` is every finite number. A tuple, list or set of values lists the values a
    field (or each item of it) may take. A name in ``RANGES`` that is not a field, or a range
    that cannot be read, is an :class:`ExperimentProtocolError`-like ``TypeError`` naming
    the ``Config``.

An un-annotated class attribute is not a dataclass field, so ``RANGES`` needs no import.

``COMMON_RANGES`` (declared once, for the package)
    The fields whose name means the same in every experiment (``horizon``, ``gamma``,
    ``nus``, ``sigma``, ``n_folds``, ...) have their range declared here, so that no
    ``Config`` needs to repeat it: ``--set horizon=0``, ``--set n_folds=1``, ``--set
    sigma=0`` or ``--set 'nus=[2.0]'`` are refused when parsed in every experiment. A
    ``Config``'s own ``RANGES`` entry replaces the common one, and a common range applies
    only to a field whose default lies in it (a ``horizon`` whose default is 0, meaning
    "the scenario's", keeps the sign rule).
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = [
    "COMMON_RANGES",
    "MAX_TRIALS",
    "ConfigError",
    "ConfigRangesError",
    "apply_overrides",
    "check_config",
    "coerce_fields",
]

MAX_TRIALS = 100_000
"""The most trials a run may have (the book's protocols have at most a thousand); more
would only fill memory with their seeds before anything runs."""


COMMON_RANGES: Mapping[str, str] = {
    # lengths, counts and sizes that cannot be zero
    "horizon": ">= 1",
    "test_horizon": ">= 1",
    "plan_horizon": ">= 1",
    "record_horizon": ">= 1",
    "n_episodes": ">= 1",
    "test_episodes": ">= 1",
    "n_iterations": ">= 1",
    "n_kernels": ">= 1",
    "n_samples": ">= 1",
    "population": ">= 1",
    "n_folds": ">= 2",  # cross-validation needs a fold to hold out and one to fit
    # discounts, probabilities, fractions
    "gamma": "(0, 1]",
    "nus": "[0, 1]",  # flattening exponents of importance weights
    "epsilon": "[0, 1]",
    "epsilons": "[0, 1]",
    "eval_epsilon": "[0, 1]",
    "noise_prob": "[0, 1]",
    "outlier_prob": "[0, 1]",
    "camera_glare_prob": "[0, 1]",
    "elite_fraction": "(0, 1]",
    # widths and standard deviations of Gaussian kernels and noise
    "sigma": "> 0",
}
"""Ranges of the fields whose name means the same in every experiment's ``Config`` (see
the module docstring)."""


class ConfigError(ValueError):
    """A config field or override is not a value the config can hold (e.g. infinity, a
    negative count, a value outside the range its ``Config`` declares)."""


class ConfigRangesError(TypeError):
    """A ``Config``'s ``RANGES`` names a field it does not have or a range that cannot be
    read (a mistake in the experiment, not in the user's input)."""


@dataclasses.dataclass(frozen=True)
class _Interval:
    low: float
    high: float
    low_closed: bool
    high_closed: bool

    def __contains__(self, value: float) -> bool:
        above = value >= self.low if self.low_closed else value > self.low
        below = value <= self.high if self.high_closed else value < self.high
        return above and below

    def __str__(self) -> str:
        if self.high == math.inf and self.low > -math.inf:
            return f"{'>=' if self.low_closed else '>'} {self.low:g}"
        if self.low == -math.inf and self.high < math.inf:
            return f"{'<=' if self.high_closed else '<'} {self.high:g}"
        if self.low == -math.inf and self.high == math.inf:
            return "finite"
        left, right = "[" if self.low_closed else "(", "]" if self.high_closed else ")"
        return f"in {left}{self.low:g}, {self.high:g}{right}"


_ANY = _Interval(-math.inf, math.inf, False, False)
_NON_NEGATIVE = _Interval(0.0, math.inf, True, False)
_TRIALS = _Interval(1.0, float(MAX_TRIALS), True, True)
_NUMBER = r"\s*([-+]?(?:inf|\d+(?:\.\d*)?(?:e[-+]?\d+)?|\.\d+(?:e[-+]?\d+)?))\s*"
_BRACKETS = re.compile(rf"^\s*([\[(]){_NUMBER},{_NUMBER}([\])])\s*$", re.IGNORECASE)
_SIDE = re.compile(rf"^\s*(>=|>|<=|<){_NUMBER}$", re.IGNORECASE)


def _parse_range(spec: Any, where: str) -> _Interval | frozenset:
    """A ``RANGES`` entry as an interval or a set of allowed values."""
    if isinstance(spec, (tuple, list, set, frozenset)):
        return frozenset(spec)
    if isinstance(spec, str):
        if spec.strip().lower() == "any":
            return _ANY
        match = _BRACKETS.match(spec)
        if match:
            left, low, high, right = match.groups()
            interval = _Interval(float(low), float(high), left == "[", right == "]")
            if interval.low <= interval.high:
                return interval
        match = _SIDE.match(spec)
        if match:
            op, bound = match.group(1), float(match.group(2))
            if op.startswith(">"):
                return _Interval(bound, math.inf, op == ">=", False)
            return _Interval(-math.inf, bound, False, op == "<=")
    raise ConfigRangesError(
        f"{where}: the range {spec!r} cannot be read; write an interval such as '[0, 1]', "
        "'(0, inf)' or '>= 1', 'any', or a tuple of allowed values"
    )


def _default(field: dataclasses.Field) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return None


@functools.cache
def _rules(cls: type) -> dict[str, tuple[Any, _Interval | frozenset | None]]:
    """Per field: (its default, its declared range or None)."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    declared = getattr(cls, "RANGES", None) or {}
    if not isinstance(declared, Mapping):
        raise ConfigRangesError(f"{cls.__qualname__}.RANGES must be a dict of field names")
    unknown = sorted(set(declared) - set(fields))
    if unknown:
        raise ConfigRangesError(
            f"{cls.__module__}.{cls.__qualname__}.RANGES names fields it does not have: "
            f"{', '.join(map(str, unknown))}"
        )
    rules = {}
    for name, f in fields.items():
        spec = declared.get(name)
        where = f"{cls.__module__}.{cls.__qualname__}.RANGES[{name!r}]"
        default = _default(f)
        if spec is not None:
            rules[name] = (default, _parse_range(spec, where))
            continue
        common = COMMON_RANGES.get(name)
        interval = None if common is None else _parse_range(common, f"COMMON_RANGES[{name!r}]")
        if interval is not None and not _numbers_within(default, interval):
            interval = None  # the name means something else in this Config
        rules[name] = (default, interval)
    return rules


def _numbers_within(default: Any, interval: _Interval | frozenset) -> bool:
    """Whether ``default`` is a number, or a non-empty sequence of them, inside
    ``interval``."""
    if isinstance(default, (tuple, list)):
        return bool(default) and all(_numbers_within(item, interval) for item in default)
    if isinstance(default, bool) or not _is_number(default):
        return False
    return isinstance(interval, _Interval) and float(default) in interval


def check_config(config: Any) -> None:
    """Check every field of a ``Config`` instance (see the module docstring).

    Raises
    ------
    ConfigError
        One line naming the first bad field, its value and what it may hold.
    ConfigRangesError
        If the ``Config``'s ``RANGES`` is itself wrong.

    Examples
    --------
    >>> import dataclasses
    >>> @dataclasses.dataclass
    ... class Config:
    ...     RANGES = {"gamma": "(0, 1]"}
    ...     n_trials: int = 10
    ...     gamma: float = 0.9
    ...     sizes: tuple = (10, 20)
    >>> check_config(Config())
    >>> check_config(Config(gamma=1.5))
    Traceback (most recent call last):
        ...
    statrl_drake.configs.ConfigError: gamma=1.5: expected a number in (0, 1]
    >>> check_config(Config(sizes=(10, -1)))
    Traceback (most recent call last):
        ...
    statrl_drake.configs.ConfigError: sizes[1]=-1: expected an int >= 0, as its default is
    """
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise TypeError(f"config must be a dataclass instance, got {type(config).__name__}")
    for name, (default, declared) in _rules(type(config)).items():
        value = getattr(config, name)
        if name == "n_trials":
            declared = _TRIALS
            default = 1 if not isinstance(default, int) else default
        _check(value, default, declared, name)


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _is_number(value: Any) -> bool:
    return _is_int(value) or isinstance(value, (float, np.floating))


def _check(value: Any, default: Any, declared: _Interval | frozenset | None, where: str) -> None:
    if isinstance(default, bool):
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(f"{where}={value!r}: expected a bool like the default {default!r}")
    elif _is_int(default) or isinstance(default, float):
        integer = _is_int(default)
        if not (_is_int(value) if integer else _is_number(value)):
            kind = "an int" if integer else "a number"
            raise ConfigError(f"{where}={value!r}: expected {kind} like the default {default!r}")
        _check_number(value, default, declared, where, integer)
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where}={value!r}: expected a str like the default {default!r}")
        _check_choice(value, declared, where)
    elif isinstance(default, (tuple, list)):
        if not isinstance(value, (tuple, list)):
            raise ConfigError(
                f"{where}={value!r}: expected a sequence like the default {tuple(default)!r}"
            )
        if default and not value:
            raise ConfigError(
                f"{where}={value!r}: expected a non-empty sequence like the default "
                f"{tuple(default)!r}"
            )
        item = _item_template(default)
        for i, entry in enumerate(value):
            _check(entry, item, declared, f"{where}[{i}]")
    else:  # None or a dict: any JSON value, with the declared range on what is inside
        _check_free(value, declared, where)


def _item_template(default: tuple | list) -> Any:
    """What each item of a sequence is checked against, standing for all of the default's
    items: for numbers the smallest (a float if any is one, so that a sign is required only
    if every item has it), for sequences their items together, for bools or strings one of
    them; None (JSON only) where the items are of different kinds."""
    if not default:
        return None
    if all(_is_number(v) for v in default):
        low = min(default)
        return float(low) if any(isinstance(v, (float, np.floating)) for v in default) else low
    kinds = {type(v) for v in default}
    if len(kinds) == 1 and isinstance(default[0], (bool, str)):
        return default[0]
    if all(isinstance(v, (tuple, list)) for v in default):
        return tuple(item for v in default for item in v)
    return None


def _check_number(
    value: Any, default: Any, declared: _Interval | frozenset | None, where: str, integer: bool
) -> None:
    kind = "an int" if integer else "a number"
    if not math.isfinite(value):
        raise ConfigError(f"{where}={value!r}: not finite (a config holds finite numbers only)")
    if isinstance(declared, frozenset):
        if value not in declared:
            raise ConfigError(f"{where}={value!r}: expected one of {_listing(declared)}")
        return
    if declared is None:
        if default > 0 or (integer and default == 0):
            if value not in _NON_NEGATIVE:
                raise ConfigError(f"{where}={value!r}: expected {kind} >= 0, as its default is")
        return
    if value not in declared:
        raise ConfigError(f"{where}={value!r}: expected {kind} {declared}")


def _check_choice(value: str, declared: _Interval | frozenset | None, where: str) -> None:
    if isinstance(declared, frozenset) and value not in declared:
        raise ConfigError(f"{where}={value!r}: expected one of {_listing(declared)}")


def _check_free(value: Any, declared: _Interval | frozenset | None, where: str) -> None:
    """A value with no default to compare with: finite numbers, declared range inside."""
    if isinstance(value, bool) or value is None:
        return
    if _is_number(value):
        if not math.isfinite(value):
            raise ConfigError(f"{where}={value!r}: not finite (a config holds finite numbers only)")
        if isinstance(declared, _Interval) and value not in declared:
            raise ConfigError(f"{where}={value!r}: expected a number {declared}")
        if isinstance(declared, frozenset) and value not in declared:
            raise ConfigError(f"{where}={value!r}: expected one of {_listing(declared)}")
    elif isinstance(value, str):
        _check_choice(value, declared, where)
    elif isinstance(value, (tuple, list)):
        for i, entry in enumerate(value):
            _check_free(entry, declared, f"{where}[{i}]")
    elif isinstance(value, Mapping):
        for key, entry in value.items():
            _check_free(entry, None, f"{where}[{key!r}]")


def _listing(values: frozenset) -> str:
    return ", ".join(sorted(repr(v) for v in values))


# ------------------------------------------------------------------ values from text, JSON
def coerce_fields(cls: type, fields: Mapping[str, Any]) -> dict[str, Any]:
    """Values read back from JSON (or given as overrides) in the form the ``Config`` holds:
    lists as tuples where the default is a tuple (nested ones too), ints as floats where the
    default is a float. Nothing is checked here; :func:`check_config` does that."""
    rules = _rules(cls)
    return {
        key: _coerce(value, rules[key][0]) if key in rules else value
        for key, value in fields.items()
    }


def _coerce(value: Any, default: Any) -> Any:
    if isinstance(default, float) and _is_int(value):
        return float(value)
    if isinstance(default, tuple) and isinstance(value, (list, tuple)):
        item = _item_template(default)
        return tuple(_coerce(v, item) for v in value)
    if isinstance(default, list) and isinstance(value, (list, tuple)):
        item = _item_template(default)
        return [_coerce(v, item) for v in value]
    return value


_NON_FINITE_WORD = re.compile(r"\b(nan|inf|infinity)\b", re.IGNORECASE)


def _parse_text(key: str, text: str, default: Any) -> Any:
    """An override given as text (``--set key=text``) as a value for a field with this
    default: a Python literal (``3``, ``0.5``, ``[1, 2]``, ``'x'``, ``True``, ``None``), or
    for a sequence field also ``a,b,c``."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        pass
    stripped = text.strip()
    sequence = isinstance(default, (tuple, list)) and stripped[:1] not in "[("
    parts = [p.strip() for p in stripped.split(",") if p.strip()]
    if sequence and isinstance(_item_template(default), str):
        return parts  # a,b,c of names
    if _NON_FINITE_WORD.search(text):
        raise ConfigError(f"{key}={text!r}: not finite (a config holds finite numbers only)")
    if sequence:
        try:
            return [ast.literal_eval(p) for p in parts]
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            return parts
    raise ConfigError(f"{key}={text!r}: not a Python literal")


def apply_overrides(config: Any, overrides: Mapping[str, Any]) -> Any:
    """``dataclasses.replace(config, **overrides)``, each value converted to the form of its
    field (text is read as a Python literal, ``a,b,c`` for a sequence) and the result
    checked by :func:`check_config`; anything else is a :class:`ConfigError` naming it."""
    cls = type(config)
    rules = _rules(cls)
    changes = {}
    for key, value in overrides.items():
        if key not in rules:
            raise ConfigError(
                f"{cls.__name__} has no field {key!r}; fields: {', '.join(sorted(rules))}"
            )
        default = rules[key][0]
        if isinstance(value, str) and not isinstance(default, str):
            value = _parse_text(key, value, default)
        changes[key] = _coerce(value, default)
    try:
        changed = dataclasses.replace(config, **changes)
    except (TypeError, ValueError) as err:  # a Config's own __post_init__ checks
        raise ConfigError(str(err)) from err
    check_config(changed)
    return changed
