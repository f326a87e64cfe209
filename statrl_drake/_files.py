"""Files from outside, read with bounds, and files written whole.

The package reads files someone may hand it (a run directory, a saved model, an Episodes
archive) and writes files a kill or a full disk may interrupt. These helpers keep both
safe, shared by :mod:`statrl_drake.io`, :class:`~statrl_drake.data.Episodes`, the runner
and :mod:`statrl_drake.runs`:

:func:`loads_json`
    ``json.loads`` that refuses nesting deeper than :data:`MAX_JSON_DEPTH` (checked on the
    text before parsing, so neither the parser nor the code that walks the result can run
    out of stack) and NaN, Infinity or a number too large for a float, which the package
    never writes.
:func:`dumps_json`
    ``json.dumps`` with sorted keys that refuses NaN and infinity: what the package writes.
:func:`check_npz_sizes`
    Refuses an ``.npz`` archive whose ``.npy`` headers declare more bytes than the members
    hold, before ``np.load`` allocates them (a 400-byte file can declare a (1e7, 1e7) array).
:func:`write_atomic`
    Writes to a temporary file beside the target, fsyncs it and renames it over the target:
    a kill or a full disk at any moment leaves the old file or the new one, never a part.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pathlib
import re
import tempfile
import zipfile
from collections.abc import Callable
from typing import IO, Any

import numpy as np

__all__ = [
    "MAX_JSON_DEPTH",
    "check_npz_sizes",
    "dumps_json",
    "json_depth",
    "loads_json",
    "save_npz",
    "write_atomic",
]

MAX_JSON_DEPTH = 100
"""The deepest nesting of lists and objects a file the package reads may have (the package
writes at most a dozen levels)."""

# A JSON string literal, unrolled so that matching it is linear in its length.
_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)


def json_depth(text: str | bytes) -> int:
    """The deepest nesting of ``[`` and ``{`` in JSON text (brackets inside strings excluded).

    Examples
    --------
    >>> json_depth('{"a": [1, [2]], "b": "[[["}')
    3
    """
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else bytes(text)
    stripped = np.frombuffer(_STRING.sub(b'""', data), dtype=np.uint8)
    if not stripped.size:
        return 0
    steps = np.isin(stripped, (ord("["), ord("{"))).astype(np.int64)
    steps -= np.isin(stripped, (ord("]"), ord("}")))
    return int(max(np.cumsum(steps).max(), 0))


class _NotFinite(ValueError):
    pass


def _reject_constant(name: str) -> None:
    raise _NotFinite(f"it holds {name}, which JSON files of this package never hold")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _NotFinite(f"it holds the number {text[:20]}, too large for a float")
    return value


def loads_json(text: str | bytes, *, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """Parse JSON text that came from outside.

    Raises
    ------
    ValueError
        One line: not JSON (``json.JSONDecodeError``), not UTF-8, nested deeper than
        ``max_depth``, or holding NaN, Infinity or a number that overflows a float.

    Examples
    --------
    >>> loads_json('{"a": [1, 2.5]}')
    {'a': [1, 2.5]}
    >>> loads_json('[' * 101 + ']' * 101)
    Traceback (most recent call last):
        ...
    ValueError: it is nested 101 deep, deeper than the 100 levels allowed
    """
    depth = json_depth(text)
    if depth > max_depth:
        raise ValueError(f"it is nested {depth} deep, deeper than the {max_depth} levels allowed")
    try:
        return json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float)
    except UnicodeDecodeError as err:
        raise ValueError(f"it is not UTF-8 text ({err.reason} at byte {err.start})") from None
    except RecursionError:  # cannot happen below max_depth; kept as a last guard
        raise ValueError("it is nested too deep to parse") from None


def dumps_json(value: Any, **kwargs: Any) -> str:
    """``json.dumps`` with sorted keys that refuses NaN and infinity (``ValueError``): the
    one spelling of every JSON file and record the package writes."""
    return json.dumps(value, sort_keys=True, allow_nan=False, **kwargs)


def check_npz_sizes(path: str | os.PathLike, error: type[Exception]) -> None:
    """Raise ``error`` if a member of the ``.npz`` at ``path`` declares, in its ``.npy``
    header, an array larger than the bytes the member holds.

    Anything else wrong with the file (not a zip, a damaged member or header) is left to
    the reader that follows: this check only keeps ``np.load`` from allocating an array
    the file cannot fill. A missing file raises ``FileNotFoundError``.
    """
    try:
        archive = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise
    except Exception:  # not a readable zip: the reader that follows says what is wrong
        return
    with archive:
        for info in archive.infolist():
            declared = _declared_bytes(archive, info)
            if declared is None:
                return  # unreadable: the reader reports it (it reads members in this order)
            shape, nbytes, header = declared
            held = info.file_size - header
            if nbytes > held:
                raise error(
                    f"{path}: {info.filename} declares an array of shape {shape} "
                    f"({nbytes} bytes) but holds {max(held, 0)} bytes"
                )


def _declared_bytes(
    archive: zipfile.ZipFile, info: zipfile.ZipInfo
) -> tuple[tuple[int, ...], int, int] | None:
    """``(shape, bytes the header declares, header length)`` of one member, or None if it
    is not an ``.npy`` member that can be read."""
    try:
        with archive.open(info) as member:
            if member.read(6) != np.lib.format.MAGIC_PREFIX:
                return (), 0, 0  # not an array: np.load reads it as raw bytes
            major = member.read(2)[:1]
            if major not in (b"\x01", b"\x02", b"\x03"):
                return None
            read = {
                b"\x01": np.lib.format.read_array_header_1_0,
                b"\x02": np.lib.format.read_array_header_2_0,
            }.get(major, np.lib.format.read_array_header_2_0)
            shape, _, dtype = read(member)
            header = member.tell() if member.seekable() else 0
    except Exception:  # a damaged member or header (zlib, zipfile, numpy's header parser)
        return None
    if dtype.hasobject:
        return None  # refused by np.load without pickle
    return tuple(shape), math.prod(int(n) for n in shape) * dtype.itemsize, header


_UMASK = os.umask(0)
os.umask(_UMASK)  # read once, at import: the mode new files get


def write_atomic(path: str | os.PathLike, write: Callable[[IO[bytes]], Any]) -> None:
    """Call ``write(handle)`` on a temporary file beside ``path``, make it durable (flush,
    fsync) and rename it over ``path``; on any error (a full disk included) remove the
    temporary file and re-raise, leaving ``path`` as it was.

    The new file gets the mode a plain ``open`` would give it (``0o666`` less the umask).
    """
    path = pathlib.Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes it private; a plain open would not
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _sync_directory(path.parent)


def _sync_directory(directory: pathlib.Path) -> None:
    """Make a rename in ``directory`` durable (POSIX; a no-op where directories cannot be
    opened)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def save_npz(path: str | os.PathLike | IO[bytes], arrays: dict[str, np.ndarray]) -> None:
    """``np.savez_compressed(path, **arrays)``, written atomically (:func:`write_atomic`).

    Like ``np.savez_compressed``, a path that does not end in ``.npz`` gets that suffix;
    an open file is written directly.
    """
    if hasattr(path, "write"):
        np.savez_compressed(path, **arrays)
        return
    target = os.fspath(path)
    if not target.endswith(".npz"):
        target += ".npz"
    write_atomic(target, lambda handle: np.savez_compressed(handle, **arrays))
