"""Loading a scenario file: YAML checked against the schema, then Drake's typed loader.

Unknown keys and values of the wrong type are reported with their full path, inside Drake's
own types too (``SimulatorConfig``, model directives), before Drake's ``yaml_load_typed``
reads the file into a :class:`~statrl_drake.drake.scenario.Scenario`; the values are then
checked against each other (:meth:`Scenario.validate
<statrl_drake.drake.scenario.Scenario.validate>`).
"""

import dataclasses
import os
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from statrl_drake.drake.scenario.checks import MAX_DEPTH, MAX_FILE_BYTES, ScenarioError
from statrl_drake.drake.scenario.files import systems_dir
from statrl_drake.drake.scenario.schema import Scenario

__all__ = ["load_scenario"]

_LEAF_TYPES = (str, int, float, bool)


def _schema_fields(schema) -> dict | None:
    """Field name -> type of a dataclass or of a Drake serialisable type (``__fields__``)."""
    if dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    drake_fields = getattr(schema, "__fields__", None)
    if isinstance(drake_fields, tuple) and all(hasattr(f, "name") for f in drake_fields):
        return {f.name: f.type for f in drake_fields}
    return None


def _check_leaf(data, schema, where: str, origin: str) -> None:
    """Report a plain value of the wrong type with its path (Drake's messages omit it)."""
    if schema is bool or data is None:
        return
    if schema is int:
        ok = isinstance(data, int) and not isinstance(data, bool)
        expected = "an integer"
    elif schema is float:
        ok = isinstance(data, (int, float)) and not isinstance(data, bool)
        if isinstance(data, str):  # YAML 1.1 reads 1e-4 (no dot) as a string; Drake does not
            try:
                float(data)
                ok = True
            except ValueError:
                ok = False
        expected = "a number"
    elif schema is str:
        ok = isinstance(data, str)
        expected = "a string"
    else:
        return
    if not ok:
        raise ScenarioError(f"{origin}: {where}: expected {expected}, got {data!r}")


def _check_keys(data, schema, where: str, origin: str) -> None:
    """Report YAML keys the schema does not know and values of the wrong type, with their
    dotted path; Drake's own types (``SimulatorConfig``, model directives) included."""
    origin_type = typing.get_origin(schema)
    if origin_type is typing.Union or type(schema).__name__ == "UnionType":
        inner = [a for a in typing.get_args(schema) if a is not type(None)]
        if len(inner) == 1 and data is not None:
            _check_keys(data, inner[0], where, origin)
        return
    if origin_type is list:
        if not isinstance(data, list):
            raise ScenarioError(f"{origin}: {where}: expected a list, got {data!r}")
        (item,) = typing.get_args(schema)
        for i, value in enumerate(data):
            _check_keys(value, item, f"{where}[{i}]", origin)
        return
    if origin_type is dict:
        if not isinstance(data, dict):
            raise ScenarioError(f"{origin}: {where}: expected a mapping, got {data!r}")
        _, value_type = typing.get_args(schema)
        for key, value in data.items():
            if not isinstance(key, str):
                raise ScenarioError(f"{origin}: {where}: keys must be strings, got {key!r}")
            _check_keys(value, value_type, f"{where}.{key}", origin)
        return
    hints = _schema_fields(schema)
    if hints is None:
        _check_leaf(data, schema, where, origin)
        return
    if not isinstance(data, dict):
        raise ScenarioError(f"{origin}: {where or 'the file'} must be a mapping, got {data!r}")
    for key, value in data.items():
        path = f"{where}.{key}" if where else str(key)
        if not isinstance(key, str) or key not in hints:
            known = ", ".join(hints)
            raise ScenarioError(f"{origin}: unknown field {path!r} (known here: {known})")
        _check_keys(value, hints[key], path, origin)


def _depth(data, limit: int) -> int:
    """Nesting depth of parsed YAML, counted without recursion, up to ``limit + 1``."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, dict | list):
            continue
        deepest = max(deepest, depth)
        if deepest > limit:
            return deepest
        children = node.values() if isinstance(node, dict) else node
        stack.extend((child, depth + 1) for child in children)
    return deepest


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Load and validate ``systems/<task>.yaml``.

    A bare task name (``"cartpole"``) is looked up in :func:`systems_dir`.

    Raises
    ------
    ScenarioError
        For a missing, oversized (:data:`MAX_FILE_BYTES`) or too deeply nested
        (:data:`MAX_DEPTH`) file, YAML that does not fit the schema, or inconsistent values;
        the message names the file and the field.
    """
    p = Path(path)
    if not p.suffix and not p.is_file():  # a folder of that name in the cwd is not a scenario
        p = systems_dir() / f"{p.name}.yaml"
    if not p.is_file():
        raise ScenarioError(f"scenario file {str(path)!r} does not exist")
    origin = str(p)
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ScenarioError(
            f"{origin}: {size} bytes, more than a scenario may have ({MAX_FILE_BYTES})"
        )
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"{origin}: cannot be read as UTF-8 text: {err}") from err
    try:
        raw = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError) as err:
        raise ScenarioError(f"{origin}: not valid YAML: {err}") from err
    if raw is None:
        raise ScenarioError(f"{origin}: the file is empty; a scenario is a YAML mapping")
    if _depth(raw, MAX_DEPTH) > MAX_DEPTH:
        raise ScenarioError(f"{origin}: nested deeper than {MAX_DEPTH} levels")
    _check_keys(raw, Scenario, "", origin)
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except Exception as err:  # noqa: BLE001 - Drake's parser raises several kinds
        raise ScenarioError(f"{origin}: {err}") from err
    return scenario.loaded_from(origin).validate(origin)
