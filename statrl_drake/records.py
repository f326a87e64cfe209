"""Trial records: ``trials.jsonl``, one line per finished trial, read back and appended.

Each line is ``{"config_hash", "index", "result", "seconds", "seed"}`` (sorted keys, no
spaces), appended unbuffered and fsync'ed the moment the trial finishes
(:func:`append_record`), so a run killed at any moment loses at most the trial that was
being written. :func:`read_trials` reads the records back: a truncated last line (a run
killed mid-write) is dropped with a note (and, with ``repair=True``, cut off the file so
that new lines can follow); any other line that is not a valid record (not JSON, NaN or
Infinity in it, a field missing or out of range) is damage, :class:`TrialsFileError`, and
the file is left as it is. A write that fails half way (a full disk) cuts its partial line
off again, so the file never holds part of a record.

Whether the records are this run's (their config hash and seeds) is the experiment
protocol's check (:mod:`statrl_drake.protocol`); the run directory around the file is
:mod:`statrl_drake.rundir`'s.
"""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import sys
from typing import Any

from statrl_drake._files import dumps_json, loads_json, write_atomic
from statrl_drake.configs import MAX_TRIALS

__all__ = ["TRIALS_FILE", "TrialsFileError", "append_record", "read_trials"]

TRIALS_FILE = "trials.jsonl"
"""The name of a run directory's trial records."""


class TrialsFileError(ValueError):
    """``trials.jsonl`` is damaged: a line that is not a truncated last line is not a record."""


def read_trials(path: os.PathLike | str, *, repair: bool = False) -> dict[int, dict]:
    """Read the records of ``trials.jsonl``, keyed by trial index.

    Parameters
    ----------
    path : path-like
        The file; a missing file reads as no trials.
    repair : bool
        If True, cut a truncated last line off the file so that new lines can be appended.

    Returns
    -------
    dict of int to dict
        The records (``index``, ``seed``, ``config_hash``, ``seconds``, ``result``). Of two
        records for one index the first is kept.

    Raises
    ------
    TrialsFileError
        If a line is not a valid record (not JSON, NaN or Infinity in it, a field missing)
        and is not a truncated last line (one without its newline: a run killed while
        writing it). The file is left as it is.
    """
    path = pathlib.Path(path)
    if not path.exists():
        return {}
    data = path.read_bytes()
    lines = data.split(b"\n")
    records: dict[int, dict] = {}
    offset = 0  # where the line being read starts: the end of the last good one
    for number, raw in enumerate(lines, start=1):
        if raw.strip():
            record, problem = _parse_record(raw)
            if record is None:
                truncated = number == len(lines)  # the last line, and no newline after it
                _handle_bad_line(path, number, problem, offset, truncated, repair)
                return records
            records.setdefault(record["index"], record)
        offset += len(raw) + 1
    if repair and data and not data.endswith(b"\n"):
        with open(path, "ab") as handle:  # a complete last record that lacks its newline
            _durable_write(handle, b"\n")
    return records


def _parse_record(raw: bytes) -> tuple[dict | None, str]:
    """``(record, "")``, or ``(None, what is wrong)``: not JSON, not UTF-8, NaN or Infinity
    (which the runner never writes), nesting deeper than ``MAX_JSON_DEPTH``, a field
    missing."""
    try:
        record = loads_json(raw)
    except json.JSONDecodeError:
        return None, "not valid JSON"
    except ValueError as err:
        return None, str(err)
    ok = (
        isinstance(record, dict)
        and _is_plain_int(record.get("index"), 0, MAX_TRIALS)
        and _is_plain_int(record.get("seed"), 0, 2**32)
        and isinstance(record.get("config_hash"), str)
        and isinstance(record.get("result"), dict)
        and isinstance(record.get("seconds", 0.0), int | float)
        and not isinstance(record.get("seconds", 0.0), bool)
    )
    if ok:
        return record, ""
    return None, "lacks index, seed, config_hash or result, or one of them is out of range"


def _is_plain_int(value: Any, low: int, high: int) -> bool:
    """An int (not a bool) in ``[low, high)``."""
    return isinstance(value, int) and not isinstance(value, bool) and low <= value < high


def _handle_bad_line(
    path: pathlib.Path, number: int, problem: str, offset: int, truncated: bool, repair: bool
) -> None:
    """Drop a truncated last line (killed mid-write); any other bad line is damage."""
    if not truncated:
        raise TrialsFileError(
            f"{path} line {number} is not a valid trial record ({problem}): the file is "
            "damaged; remove or repair that line, or rerun with fresh=True (--fresh) to start "
            "over"
        )
    print(
        f"statrl: {path} line {number} is truncated (a run was killed while writing it); "
        "ignoring it, that trial will be rerun",
        file=sys.stderr,
    )
    if repair:
        with open(path, "r+b") as handle:
            handle.truncate(offset)
            _durable_write(handle, b"")


def _durable_write(handle: Any, data: bytes) -> None:
    handle.write(data)
    handle.flush()
    os.fsync(handle.fileno())


def record_line(record: dict) -> bytes:
    """A record as its line of ``trials.jsonl`` (sorted keys, no spaces, no newline)."""
    return dumps_json(record, separators=(",", ":")).encode()


def append_record(handle: Any, record: dict) -> None:
    """Append one record as a line and make it durable before returning; if the write
    fails (a full disk), cut what part of the line was written, so the file never holds a
    partial record, and re-raise.

    ``handle`` is unbuffered (``open(path, "ab", buffering=0)``): no part of a failed line
    waits in a buffer to be written later.
    """
    data = memoryview(record_line(record) + b"\n")
    fd = handle.fileno()
    start = os.fstat(fd).st_size
    try:
        while data:
            data = data[handle.write(data) :]
        os.fsync(fd)
    except OSError:
        with contextlib.suppress(OSError):
            os.ftruncate(fd, start)
        raise


def restamp_trials(trials_path: pathlib.Path, old: str, new: str) -> None:
    """Rewrite ``trials.jsonl`` (atomically) with the records under hash ``old`` under
    ``new``: trials of a stored config completed with defaults become this config's."""
    lines = []
    for raw in trials_path.read_bytes().split(b"\n"):
        if raw.strip():
            record = json.loads(raw)
            if record["config_hash"] == old:
                record["config_hash"] = new
            raw = record_line(record)
        lines.append(raw)
    data = b"\n".join(lines)
    write_atomic(trials_path, lambda handle: handle.write(data))
