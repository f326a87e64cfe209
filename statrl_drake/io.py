"""Saving and loading learned objects: ``.npz`` archives of plain arrays and JSON, no pickle.

:func:`save` writes a policy (with its features), a PGPE prior, a fitted transition model
(LSCDE, eps-KDE, GP, a reducer or a reduced model) or a search result to one ``.npz``
file; :func:`load` reads it back as an object that gives the same predictions bit for bit
(``log_density``, ``sample`` with the same seed, actions and log-probabilities, prior
draws). :class:`Saveable` adds ``obj.save(path)`` and ``Class.load(path)`` to those classes.

The archive holds one array per numpy array of the object and an array ``metadata``: a
JSON string ``{"format": "statrl_drake", "format_version": 1, "class": name, "state":
...}``. The state is the object's own ``_state()`` dict, with every numpy array replaced
by ``{"$array": key}`` (the key of its array in the archive) and every nested object by
``{"$class": name, "state": ...}``. Each class says in one place what its state is:
the fitted attributes it declares in ``FITTED`` (:class:`Fitted`: kind, shape, checks,
defaults and older names), from which :class:`Saveable` writes ``_state(self) -> dict``
and its inverse ``_from_state(cls, state) -> obj``, which validates what it is given
(shapes, finiteness, ranges); a class with other state writes the two itself. Only the
classes of :data:`CLASSES` are saved or loaded, each by its name, so loading never runs
code the file names. :class:`~statrl_drake.data.Episodes` keep their own archive (:meth:`Episodes.save`);
:func:`save` and :func:`load` accept them too.

``save`` checks the state by rebuilding the object from it in memory before writing, so it
never writes a file that ``load`` refuses.

Examples
--------
>>> import tempfile, pathlib
>>> from statrl_drake.policies import GaussianPrior
>>> path = pathlib.Path(tempfile.mkdtemp()) / "prior.npz"
>>> save(GaussianPrior([0.0, 1.0], tau=0.5), path)
>>> load(path)
GaussianPrior(B=2, eta=array([0., 1.]), tau=array([0.5, 0.5]))
"""

from __future__ import annotations

import importlib
import inspect
import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from statrl_drake._files import check_npz_sizes, loads_json, save_npz
from statrl_drake.data import Episodes, EpisodesFileError, read_npz

__all__ = [
    "CLASSES",
    "FORMAT_VERSION",
    "Fitted",
    "ModelFileError",
    "Saveable",
    "load",
    "save",
    "state_array",
    "state_number",
]

FORMAT_VERSION = 1
FORMAT = "statrl_drake"
METADATA = "metadata"

_OTHER_CLASSES: dict[str, str] = {
    "ConstantFeature": "statrl_drake.features.base",
    "FeatureConcat": "statrl_drake.features.base",
    "GaussianKernel": "statrl_drake.features.base",
    "LinearStateFeatures": "statrl_drake.features.base",
    "StateActionCopy": "statrl_drake.features.base",
    "DeterministicLinearPolicy": "statrl_drake.policies.continuous",
    "EpsilonGreedyPolicy": "statrl_drake.policies.discrete",
    "GaussianLinearPolicy": "statrl_drake.policies.continuous",
    "GaussianPrior": "statrl_drake.policies.prior",
    "GibbsPolicy": "statrl_drake.policies.discrete",
    "GreedyPolicy": "statrl_drake.policies.discrete",
    "TabularPolicy": "statrl_drake.policies.discrete",
    "UniformPolicy": "statrl_drake.policies.discrete",
    "FixedProjection": "statrl_drake.reduction.composite",
    "ReducedDensity": "statrl_drake.reduction.composite",
    "SCEReducer": "statrl_drake.reduction.reducers",
    "SMIReducer": "statrl_drake.reduction.reducers",
    "SearchResult": "statrl_drake.search.common",
    "ModelBasedResult": "statrl_drake.model_based",
    "Episodes": "statrl_drake.data",
}


class _Classes(Mapping):
    """Class name -> defining module: the density estimators from their registry
    (:func:`statrl_drake.density.registry.registered`, every registered class that is
    :class:`Saveable`), the others listed here. Read-only; the registry is consulted on
    first use, not when this module is imported (the estimators' modules import it)."""

    def __init__(self, others: Mapping[str, str]) -> None:
        self._others = dict(others)
        self._all: dict[str, str] | None = None

    def _index(self) -> dict[str, str]:
        if self._all is None:
            from statrl_drake.density.registry import registered

            density = {
                cls.__name__: cls.__module__
                for cls in registered().values()
                if issubclass(cls, Saveable)
            }
            clash = set(density) & set(self._others)
            if clash:
                raise RuntimeError(f"classes named twice in statrl_drake.io: {sorted(clash)}")
            self._all = {**density, **self._others}
        return self._all

    def __getitem__(self, name: str) -> str:
        return self._index()[name]

    def __iter__(self):
        return iter(self._index())

    def __len__(self) -> int:
        return len(self._index())

    def __repr__(self) -> str:
        return f"CLASSES({self._index()!r})"


CLASSES: Mapping[str, str] = _Classes(_OTHER_CLASSES)
"""Every class :func:`save` writes and :func:`load` reads: name -> defining module (the
density estimators' entries come from :mod:`statrl_drake.density.registry`)."""


class ModelFileError(ValueError):
    """A file given to :func:`load` is not a valid archive of a saved object.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import numpy as np
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "theta.npy"
    >>> np.save(path, np.zeros(3))
    >>> try:
    ...     load(path)
    ... except ModelFileError as error:
    ...     print(str(error).endswith("statrl_drake.io.save writes .npz files"))
    True
    """


class _StateError(ValueError):
    """A state that does not rebuild its object; the message names the class."""


class Saveable:
    """``obj.save(path)`` and ``Class.load(path)`` through :func:`save` and :func:`load`.

    A class that declares its fitted attributes in ``FITTED`` (a mapping of attribute name
    to :class:`Fitted`, in an order where each named dimension is first met in an array
    that fixes it) gets ``_state`` and ``_from_state`` from the declaration: the state is
    the constructor arguments and the declared fitted attributes present, and loading
    rebuilds the object from the arguments and checks and sets each declared attribute
    (none present: an unfitted object). Afterwards ``_restore`` (empty by default) rebuilds
    what the object derives from them and checks what the declaration cannot. Classes
    with other state write ``_state`` and ``_from_state`` themselves.
    """

    FITTED: Mapping[str, Fitted] = {}

    def save(self, path: str | os.PathLike) -> None:
        """Write this object to ``path`` (an ``.npz`` archive; see :mod:`statrl_drake.io`)."""
        save(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike):
        """Read an object written by :meth:`save`; :class:`ModelFileError` if ``path`` holds
        anything but an instance of this class."""
        return load(path, expected=cls)

    def _state(self) -> dict:
        """The constructor arguments and the declared fitted attributes present."""
        if not self.FITTED:
            raise TypeError(f"{type(self).__name__} declares no FITTED attributes to save")
        fitted = {name: getattr(self, name) for name in self.FITTED if hasattr(self, name)}
        return {"params": init_params(self), "fitted": fitted}

    @classmethod
    def _from_state(cls, state: dict):
        obj = cls(**state["params"])
        fitted = state["fitted"]
        if not fitted:
            return obj
        dims: dict[str, int] = {}
        for name, spec in cls.FITTED.items():
            setattr(obj, name, spec.read(fitted, name, dims, obj))
        obj._restore()
        return obj

    def _restore(self) -> None:
        """Rebuild derived fitted state after loading (and check it); nothing by default."""


class Fitted:
    """The declared form of one fitted attribute, read back by :meth:`read` on load.

    Parameters
    ----------
    kind : {"array", "number", "object", "value"}
        A numpy array; a finite number; a saved object (or a list of them) of the classes
        in :data:`CLASSES`; any other value :func:`save` can write (JSON-like), unchecked.
    shape : sequence of str or int, optional
        An array's shape: an int is a fixed length, a name a dimension shared by every
        attribute that uses it (bound where first met), ``None`` any length.
    positive, finite, integer : bool
        The checks of :func:`state_array` and :func:`state_number` (``positive``: every
        entry ``> 0``).
    nullable : bool
        ``None`` is a valid value (e.g. a cross-validation grid when nothing was chosen).
    default : callable, optional
        ``default(obj, dims)`` gives the value when a file lacks the attribute (files
        written before it existed); without it a missing attribute is an error.
    old_names : tuple of str
        Names the attribute was saved under before (read when its own name is missing).
    choices : tuple, optional
        The values a ``"value"`` attribute may take.
    """

    def __init__(self, kind: str = "array", shape=None, *, positive: bool = False,
                 finite: bool = True, integer: bool = False, nullable: bool = False,
                 default=None, old_names: tuple[str, ...] = (), choices=None) -> None:  # fmt: skip
        if kind not in ("array", "number", "object", "value"):
            raise ValueError(f"kind must be 'array', 'number', 'object' or 'value', got {kind!r}")
        self.kind, self.shape = kind, None if shape is None else tuple(shape)
        self.positive, self.finite, self.integer = positive, finite, integer
        self.nullable, self.default, self.old_names = nullable, default, tuple(old_names)
        self.choices = None if choices is None else tuple(choices)

    def read(self, fitted: Mapping, name: str, dims: dict, obj):
        """The checked value of ``name`` from a saved ``fitted`` dict (``dims`` binds the
        named dimensions); ``ValueError`` naming ``name``."""
        key = next((k for k in (name, *self.old_names) if k in fitted), None)
        if key is None:
            if self.default is None:
                raise ValueError(f"{name} is missing")
            return self.default(obj, dims)
        value = fitted[key]
        if value is None and self.nullable:
            return None
        if self.kind == "number":
            return state_number({name: value}, name, positive=self.positive, integer=self.integer)
        if self.kind == "value":
            if self.choices is not None and value not in self.choices:
                raise ValueError(f"{name} must be one of {self.choices}, got {value!r}")
            return value
        if self.kind == "object":
            items = value if isinstance(value, list) else [value]
            for item in items:
                if _saveable_class(item) is None:
                    raise ValueError(f"{name} holds a {type(item).__name__}, not a saved object")
            return value
        shape = None
        if self.shape is not None:
            shape = [dims.get(d, None) if isinstance(d, str) else d for d in self.shape]
        array = state_array(
            {name: value}, name, shape, finite=self.finite, integer=self.integer
        )
        if self.shape is not None:
            for d, got in zip(self.shape, array.shape, strict=True):
                if isinstance(d, str):
                    dims.setdefault(d, got)
        if self.positive and np.any(array <= 0):
            raise ValueError(f"{name} must be positive")
        return array


# ------------------------------------------------------------- state validation
def state_array(
    state: Mapping,
    name: str,
    shape: Sequence[int | None] | None = None,
    *,
    finite: bool = True,
    integer: bool = False,
) -> np.ndarray:
    """``state[name]`` as a float (or int64) array, checked; ``ValueError`` naming ``name``.

    ``shape`` gives the expected shape, ``None`` for a free axis; ``finite`` refuses NaN and
    infinity; ``integer`` expects integers.
    """
    if name not in state:
        raise ValueError(f"{name} is missing")
    value = state[name]
    if not isinstance(value, np.ndarray):
        raise ValueError(f"{name} must be an array, got {type(value).__name__}")
    if integer:
        if value.dtype.kind not in "iu":
            raise ValueError(f"{name} has dtype {value.dtype}, expected integers")
        value = value.astype(np.int64)
    else:
        if value.dtype.kind not in "biuf":
            raise ValueError(f"{name} has dtype {value.dtype}, expected numbers")
        value = value.astype(float)
    if shape is not None:
        ok = value.ndim == len(shape) and all(
            want is None or got == want for got, want in zip(value.shape, shape, strict=False)
        )
        if not ok:
            expected = "(" + ", ".join("n" if s is None else str(s) for s in shape)
            expected += ",)" if len(shape) == 1 else ")"
            raise ValueError(f"{name} has shape {value.shape}, expected {expected}")
    if finite and not np.all(np.isfinite(value)):
        raise ValueError(f"{name} contains NaN or inf")
    return value


def state_number(
    state: Mapping, name: str, *, positive: bool = False, integer: bool = False
) -> float | int:
    """``state[name]`` as a finite float (or int), checked; ``ValueError`` naming ``name``."""
    if name not in state:
        raise ValueError(f"{name} is missing")
    value = state[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if integer and not isinstance(value, int):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not math.isfinite(value) or (positive and not value > 0):
        raise ValueError(f"{name} must be {'positive and ' if positive else ''}finite, got {value}")
    return value if integer else float(value)


def init_params(obj) -> dict:
    """The constructor arguments of an estimator, read back from its attributes
    (scikit-learn's ``get_params``): the hyper-parameter half of its state."""
    names = inspect.signature(type(obj).__init__).parameters
    return {name: getattr(obj, name) for name in names if name != "self"}


def fitted_attributes(obj, names: Sequence[str]) -> dict:
    """The fitted attributes among ``names`` that ``obj`` has (none before ``fit``)."""
    return {name: getattr(obj, name) for name in names if hasattr(obj, name)}


# --------------------------------------------------------------------- encoding
class _Encoder:
    """Turns a state into JSON, collecting its arrays under keys ``a0, a1, ...``."""

    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}

    def value(self, value: Any, where: str) -> Any:
        if _saveable_class(value) is not None:
            return self.object(value, where)
        if isinstance(value, np.ndarray):
            if value.dtype.kind not in "biuf":
                raise TypeError(f"{where}: an array of dtype {value.dtype} cannot be saved")
            key = f"a{len(self.arrays)}"
            self.arrays[key] = value
            return {"$array": key}
        if isinstance(value, np.generic):
            value = value.item()
        if value is None or isinstance(value, (bool, int, str)):
            return value
        if isinstance(value, float):
            return value if math.isfinite(value) else {"$float": repr(value)}
        if isinstance(value, np.random.Generator):
            bits = value.bit_generator
            return {"$rng": type(bits).__name__, "state": bits.state}
        if isinstance(value, (list, tuple)):
            return [self.value(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if isinstance(value, Mapping):
            if all(isinstance(k, str) and not k.startswith("$") for k in value):
                return {k: self.value(v, f"{where}.{k}") for k, v in value.items()}
            if all(isinstance(k, (int, np.integer)) for k in value):
                items = [[int(k), self.value(v, f"{where}[{k}]")] for k, v in value.items()]
                return {"$intdict": items}
        raise TypeError(f"{where}: a {type(value).__name__} cannot be saved")

    def object(self, obj, where: str) -> dict:
        name = _saveable_class(obj)
        if name is None:
            raise TypeError(
                f"{where}: a {type(obj).__name__} cannot be saved; statrl_drake.io saves "
                f"{', '.join(sorted(CLASSES))}"
            )
        return {"$class": name, "state": self.value(obj._state(), name)}


def _saveable_class(obj) -> str | None:
    cls = type(obj)
    if CLASSES.get(cls.__name__) == cls.__module__ and hasattr(cls, "_from_state"):
        return cls.__name__
    return None


class _Decoder:
    """The inverse of :class:`_Encoder`: JSON and arrays back to objects."""

    def __init__(self, arrays: Mapping[str, np.ndarray]) -> None:
        self.arrays = arrays

    def value(self, value: Any, where: str) -> Any:
        if isinstance(value, list):
            return [self.value(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if not isinstance(value, dict):
            return value
        if "$class" in value:
            return self.object(value, where)
        if "$array" in value:
            key = value["$array"]
            if not isinstance(key, str) or key not in self.arrays or key == METADATA:
                raise _StateError(f"{where}: the archive lacks its array {key!r}")
            array = self.arrays[key]
            if array.dtype.kind not in "biuf":
                raise _StateError(f"{where} has dtype {array.dtype}, expected numbers")
            return array
        if "$float" in value:
            if value["$float"] not in ("nan", "inf", "-inf"):
                raise _StateError(f"{where}: {value['$float']!r} is not a float")
            return float(value["$float"])
        if "$rng" in value:
            return _generator(value, where)
        if "$intdict" in value:
            items = value["$intdict"]
            if not isinstance(items, list) or not all(
                isinstance(i, list) and len(i) == 2 and isinstance(i[0], int) for i in items
            ):
                raise _StateError(f"{where}: a malformed integer-keyed dict")
            return {k: self.value(v, f"{where}[{k}]") for k, v in items}
        return {k: self.value(v, f"{where}.{k}") for k, v in value.items()}

    def object(self, value: dict, where: str):
        name = value["$class"]
        cls = _class(name)
        state = value.get("state")
        if not isinstance(state, dict):
            raise _StateError(f"{where}: {name} has no state dict")
        state = self.value(state, name)
        try:
            return cls._from_state(state)
        except _StateError:
            raise
        except (
            ValueError,
            TypeError,
            KeyError,
            AttributeError,
            ArithmeticError,
            LookupError,
        ) as err:
            text = f"{err.args[0]!r} is missing" if isinstance(err, KeyError) else str(err)
            raise _StateError(f"invalid {name}: {text}") from err


def _class(name: Any) -> type:
    if not isinstance(name, str) or name not in CLASSES:
        raise _StateError(f"unknown class {name!r}; statrl_drake.io loads {', '.join(CLASSES)}")
    return getattr(importlib.import_module(CLASSES[name]), name)


def _generator(value: dict, where: str) -> np.random.Generator:
    bit_generators = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
    if value["$rng"] not in bit_generators:
        raise _StateError(f"{where}: unknown bit generator {value['$rng']!r}")
    bits = getattr(np.random, value["$rng"])()
    try:
        bits.state = value["state"]
    except (TypeError, ValueError, KeyError, OverflowError) as err:
        raise _StateError(f"{where}: invalid {value['$rng']} state") from err
    return np.random.Generator(bits)


# ------------------------------------------------------------------ save, load
def save(obj, path: str | os.PathLike) -> None:
    """Write ``obj`` to ``path`` as a compressed ``.npz`` (plain arrays and JSON).

    ``obj`` is an instance of a class in :data:`CLASSES`; nested objects (a policy's
    features, a reduced model's reducer and estimator, a result's model) are saved with
    it. :class:`~statrl_drake.data.Episodes` are written by :meth:`Episodes.save`.

    Raises
    ------
    TypeError
        If ``obj`` or something inside it cannot be saved (a class not in :data:`CLASSES`,
        a Python function such as a kernel's ``transform``), naming where it is.
    ValueError
        If the state does not rebuild the object (it would not load).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from statrl_drake.features import GaussianKernel, StateActionCopy
    >>> from statrl_drake.policies import GibbsPolicy
    >>> policy = GibbsPolicy(StateActionCopy(GaussianKernel([0.0, 1.0], 0.5), 2), tau=0.1)
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "policy.npz"
    >>> save(policy, path)
    >>> load(path).probabilities([[0.5]])
    array([[0.5, 0.5]])
    """
    if isinstance(obj, Episodes):
        obj.save(path)
        return
    encoder = _Encoder()
    root = encoder.object(obj, type(obj).__name__)
    try:  # what load would rebuild, before anything is written
        _Decoder(encoder.arrays).object(root, root["$class"])
    except _StateError as err:
        raise ValueError(f"{type(obj).__name__} cannot be saved: {err}") from err
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "class": root["$class"]}
    meta["state"] = root["state"]
    text = json.dumps(meta, allow_nan=False, separators=(",", ":"))
    save_npz(path, {METADATA: np.array(text), **encoder.arrays})


def load(path: str | os.PathLike, expected: type | None = None):
    """Read an object written by :func:`save` (or an :class:`Episodes` archive).

    Parameters
    ----------
    path : path-like
    expected : type, optional
        Refuse a file that holds anything but an instance of this class.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ModelFileError
        One line naming ``path`` and what is wrong: a damaged archive, a plain ``.npy``,
        missing or invalid metadata, another format version, an unknown or unexpected
        class, a missing array, arrays of the wrong shape or with NaN or infinity.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from statrl_drake.policies import GaussianPrior
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "prior.npz"
    >>> GaussianPrior([0.0], tau=2.0).save(path)
    >>> GaussianPrior.load(path).tau
    array([2.])
    """
    check_npz_sizes(path, ModelFileError)
    arrays = read_npz(path, ModelFileError, "statrl_drake", "statrl_drake.io.save")
    if METADATA not in arrays and {"format_version", "states", "actions"} <= set(arrays):
        try:
            obj = Episodes.load(path)
        except EpisodesFileError as err:
            raise ModelFileError(str(err)) from err
        return _check_expected(path, obj, expected)
    meta = _metadata(path, arrays)
    try:
        obj = _Decoder(arrays).object({"$class": meta["class"], "state": meta["state"]}, "")
    except _StateError as err:
        raise ModelFileError(f"{path}: {err}") from err
    return _check_expected(path, obj, expected)


def _metadata(path, arrays: Mapping[str, np.ndarray]) -> dict:
    if METADATA not in arrays:
        raise ModelFileError(f"{path} lacks the array {METADATA!r}; statrl_drake.io.save writes it")
    raw = arrays[METADATA]
    if raw.shape != () or raw.dtype.kind != "U":
        raise ModelFileError(f"{path}: {METADATA} must be a JSON string, got dtype {raw.dtype}")
    try:
        meta = loads_json(str(raw))
    except ValueError as err:
        raise ModelFileError(f"{path}: {METADATA} is not valid JSON: {err}") from err
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ModelFileError(f"{path}: {METADATA} is not that of a statrl_drake.io archive")
    version = meta.get("format_version")
    if version != FORMAT_VERSION or isinstance(version, bool):
        raise ModelFileError(f"{path} has format version {version!r}, expected {FORMAT_VERSION}")
    for key in ("class", "state"):
        if key not in meta:
            raise ModelFileError(f"{path}: {METADATA} lacks {key!r}")
    return meta


def _check_expected(path, obj, expected: type | None):
    if expected is not None and not isinstance(obj, expected):
        raise ModelFileError(f"{path} holds a {type(obj).__name__}, expected a {expected.__name__}")
    return obj
