"""Run an experiment's trials: seeds, a process pool, streamed results, resume, progress.

The experiment protocol
-----------------------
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
``run_trial(config, seed) -> dict``, or ``run_trial(config, seed, progress=None) -> dict``
    One trial, a pure function of ``(config, seed)``: no global random state, no reading of
    files other trials write. ``seed`` is an int in ``[0, 2**32)``; make the trial's generators
    from it (``np.random.default_rng(seed)``, or ``np.random.SeedSequence(seed).spawn(k)`` for
    several independent streams; Drake's ``RandomGenerator(seed)`` accepts it as is). It must
    not read ``config.n_trials``: that field is left out of the config hash so that a run can be
    extended with more trials (see below). The result must be a dict of JSON values; numpy
    arrays and scalars are converted to lists and Python numbers. NaN and infinity are
    *rejected* with an error naming where they are (JSON cannot hold them, and writing them as
    strings would hide a broken trial): where a value is legitimately undefined, return
    ``None`` and say so in the experiment.

    A ``run_trial`` that takes a ``progress`` keyword gets a callable
    ``progress(done: int, total: int) -> None`` to report how far the trial is (e.g. after
    each policy update: ``progress(k + 1, n_updates)``); the runner shows the reports of the
    running trials beside its bar (``trial 3: 420/1000``), on every backend (serial, process
    pool, Ray). The runner always passes a callable (a no-op when nothing is shown); it is cheap (at
    most one report per :data:`PROGRESS_INTERVAL` seconds leaves the trial, plus the first
    and the last, ``done >= total``), so call it as often as is natural. It must not change
    the result. Whether ``run_trial`` takes it is read from its signature (a ``progress``
    parameter or ``**kwargs``); a two-argument ``run_trial`` is called as before. Default it
    to ``None`` so the trial can also be called directly.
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
    ``os.replace``, and returns the moved paths; a ``plot`` that raises or is killed leaves
    the previous figures whole. So write only into ``out_dir`` and read nothing from it.
``artifacts(config, trials, summary, out_dir) -> list[pathlib.Path]`` (optional)
    Other outputs, e.g. a Meshcat HTML recording of a learned policy; staged like ``plot``'s.

Seeds
-----
Trial ``i`` of a run with root seed ``r`` gets the seed drawn from the ``i``-th child of
``np.random.SeedSequence(r)``, i.e. ``SeedSequence(r).spawn(n)[i]``, which is
``SeedSequence(r, spawn_key=(i,))`` for every ``n > i``: the seed of trial ``i`` does not
depend on how many trials are run, so ``--trials 10`` then ``--trials 50`` reuses the first ten.
The child's first 32-bit word of state is the int handed to ``run_trial`` (see
:func:`trial_seeds`).

Files in ``out_dir``
--------------------
``trials.jsonl``
    One line per finished trial, appended (flushed and fsync'ed) the moment it finishes:
    ``{"config_hash", "index", "result", "seconds", "seed"}``. On a rerun into the same
    directory the trials already there are loaded, not recomputed: kill a run half way, rerun
    it, and nothing is lost and nothing is computed twice. A truncated last line (the run was
    killed mid-write) is dropped with a note and that trial is rerun. Lines written under a
    different config hash or root seed raise :class:`ResumeMismatchError` instead of mixing
    results; pass ``fresh=True`` (``--fresh``) to start over. A stored ``config.json`` that
    lacks a field the Config has gained since counts as having that field's default
    (:func:`complete_config_fields`): if, so completed, it is this run's config, its trials
    are kept and rewritten (atomically) under this config's hash, so adding an option to
    an experiment keeps its stored runs. A stored field the Config no longer has still
    refuses. Lines for trials beyond
    ``n_trials`` are kept on disk and left out of the summary.
    A line that is not a valid record (not JSON, NaN or Infinity in it, a field missing)
    and is not a truncated last line raises :class:`TrialsFileError`; the file is not
    touched.
``config.json``
    The experiment, module, full config, config hash, root seed, ``quick`` flag and the
    ``outputs`` (figures, artifacts) the runs into this directory wrote, which ``--fresh``
    removes.
``summary.json``
    ``summarize``'s dict with sorted keys plus ``"meta"``: experiment, module, n_trials,
    root_seed, quick, config_hash, elapsed_seconds (wall time of this invocation),
    trial_seconds (summed over all trials, resumed ones included) and version.

The config hash is the SHA-256 of the canonical JSON of the experiment name and the config's
fields, ``n_trials`` excepted. A run holds an exclusive lock on ``out_dir`` (``.lock``) from
before it reads ``trials.jsonl`` until its last figure or artifact is in place, so two runs
(``--fresh`` included) never interleave. ``config.json`` and ``summary.json`` are written to
a temporary file beside them and renamed over them, figures and artifacts staged (see
``plot``): a kill at any moment leaves each output old or new, never truncated.

An existing ``out_dir`` is used only if it is empty or a run directory (its
``config.json`` is a run's); one holding files the runner did not write is refused
(:class:`OutputDirError`) unless ``fresh=True``, which writes beside them and removes only
the runner's own files (``trials.jsonl``, ``summary.json``, the listed outputs). A
``config.json``, ``summary.json`` or ``trials.jsonl`` that is not a run's is never
overwritten or removed, with ``fresh`` or without. A full disk while a trial's record is
written cuts the partial line off again and ends the run with :class:`OutputDirError`
(the trials recorded before are kept; rerun to resume).

The config is checked (:func:`statrl_drake.configs.check_config`: every field a JSON value
of its default's type, finite, of its default's sign or in the range its ``Config`` declares
in ``RANGES``, ``n_trials`` in ``[1, MAX_TRIALS]``: :class:`ConfigError`) before ``out_dir``
is created, by :func:`run_trials` before any trial runs and by
:func:`statrl_drake.runs.load_run` on a stored config; an ``out_dir`` that is a file or
cannot be created or written raises :class:`OutputDirError` before any trial runs.

Backends
--------
Where the trials run is a backend (:mod:`statrl_drake.backends`): ``"serial"`` (this
process), ``"process"`` (a ``"spawn"`` process pool of ``workers`` processes; Drake and
``fork`` do not mix) or ``"ray"`` (one Ray task per trial, on an existing cluster or a local
one). By default one worker runs serially and more use the process pool. The backends only
carry trials, their progress reports and their outcomes: streaming into ``trials.jsonl``,
resuming, the progress bar and failures are handled here, in one place, so a run gives the
same ``trials.jsonl`` lines (``seconds`` aside) and the same summary (``meta`` aside) on
every backend, and a run killed on one resumes on any other. The process and Ray workers
import ``run_trial``'s module by name, so the experiment must be an importable module (on a
cluster: installed on every node), not a ``__main__`` script. Results are sorted by trial
index before ``summarize``.

Pool workers die with the main process, however it ends: on Linux the kernel kills them when
it exits (``PR_SET_PDEATHSIG``, so even after SIGKILL), elsewhere a thread in each worker
watches the parent's pid. Workers ignore SIGINT; on Ctrl-C (or SIGTERM under ``statrl``,
which turns it into the same ``KeyboardInterrupt``) the main process terminates them (on Ray:
cancels the trials' tasks) at once and the interrupt propagates: finished trials are kept,
the run resumes. Trial progress reports travel from pool workers over a ``SimpleQueue``,
from Ray workers through a small actor, both drained by the main process.

A trial that raises records nothing; the other trials still run and are kept, then
:class:`TrialError` names every failed trial's index and seed. Rerunning retries only those.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import functools
import hashlib
import inspect
import json
import math
import os
import pathlib
import shutil
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from statrl_drake._files import loads_json, write_atomic
from statrl_drake.backends import (
    BACKENDS,
    Backend,
    ProcessBackend,
    RemoteTraceback,
    SerialBackend,
    die_with_parent,
    make_backend,
)
from statrl_drake.configs import (
    MAX_TRIALS,
    ConfigError,
    apply_overrides,
    check_config,
)

try:  # POSIX only; elsewhere runs are simply not locked.
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

__all__ = [
    "BACKENDS",
    "CONFIG_FILE",
    "MAX_TRIALS",
    "PROGRESS_INTERVAL",
    "SUMMARY_FILE",
    "TRIALS_FILE",
    "ConfigError",
    "ExperimentProtocolError",
    "OutputDirError",
    "ResumeMismatchError",
    "RunLockedError",
    "RunResult",
    "TrialError",
    "TrialFailure",
    "TrialsFileError",
    "apply_overrides",
    "check_config",
    "complete_config_fields",
    "config_hash",
    "config_to_dict",
    "die_with_parent",
    "experiment_name",
    "format_report",
    "load_experiment",
    "read_trials",
    "run_experiment",
    "run_trials",
    "to_json_value",
    "trial_seeds",
]

TRIALS_FILE = "trials.jsonl"
SUMMARY_FILE = "summary.json"
CONFIG_FILE = "config.json"
LOCK_FILE = ".lock"
STAGING_PREFIX = ".staging-"
PROGRESS_INTERVAL = 0.25
"""Seconds between two progress reports of one trial that reach the main process."""

_REQUIRED = ("Config", "run_trial", "summarize", "plot")
_HASH_EXCLUDED = frozenset({"n_trials"})


# --------------------------------------------------------------------------- errors, results


class ExperimentProtocolError(TypeError):
    """An experiment module lacks a part of the protocol (see this module's docstring)."""


class RunLockedError(RuntimeError):
    """Another run holds ``out_dir``."""


class ResumeMismatchError(ValueError):
    """``trials.jsonl`` in ``out_dir`` was written by a run with another config or root seed."""


class TrialsFileError(ValueError):
    """``trials.jsonl`` is damaged: a line that is not a truncated last line is not a record."""


class OutputDirError(OSError):
    """``out_dir`` cannot be used: it is a file, or it cannot be created or written."""


@dataclass(frozen=True)
class TrialFailure:
    """One trial that raised: its index, seed, the error and its formatted traceback."""

    index: int
    seed: int
    error: str
    traceback: str = ""
    exception: BaseException | None = field(default=None, compare=False, repr=False)


class TrialError(RuntimeError):
    """One or more trials raised; the finished ones are kept.

    Attributes
    ----------
    failures : list of TrialFailure
        The failed trials, sorted by index.
    """

    def __init__(self, failures: Sequence[TrialFailure], where: str = "") -> None:
        self.failures = sorted(failures, key=lambda failure: failure.index)
        lines = [f"trial {f.index} (seed {f.seed}) failed: {f.error}" for f in self.failures]
        head = f"{len(self.failures)} trial(s) failed"
        tail = f"\nthe other trials are kept in {where}; rerun to retry only these" if where else ""
        super().__init__(head + ":\n  " + "\n  ".join(lines) + tail)


@dataclass
class RunResult:
    """What :func:`run_experiment` produced.

    Attributes
    ----------
    out_dir : pathlib.Path
        The run's directory.
    summary : dict
        The content of ``summary.json`` (``"meta"`` included).
    trials : list of dict
        The results of trials ``0 .. n_trials - 1``, in trial order.
    figures, artifacts : list of pathlib.Path
        What ``plot`` and ``artifacts`` wrote.
    trials_path, summary_path, config_path : pathlib.Path
        ``trials.jsonl``, ``summary.json`` and ``config.json``.
    """

    out_dir: pathlib.Path
    summary: dict
    trials: list[dict]
    figures: list[pathlib.Path]
    artifacts: list[pathlib.Path]
    trials_path: pathlib.Path
    summary_path: pathlib.Path
    config_path: pathlib.Path
    seeds: list[int] = field(default_factory=list)


# --------------------------------------------------------------------------- seeds


def trial_seeds(root_seed: int, n_trials: int) -> list[int]:
    """The seeds of trials ``0 .. n_trials - 1`` of a run with the given root seed.

    Parameters
    ----------
    root_seed : int
        Non-negative root seed of the run.
    n_trials : int
        How many seeds to make.

    Returns
    -------
    list of int
        ``seeds[i]`` is the first 32-bit word of ``np.random.SeedSequence(root_seed).spawn(
        n_trials)[i]``; it depends on ``root_seed`` and ``i`` only, not on ``n_trials``.
    """
    _check_int("root_seed", root_seed, minimum=0)
    _check_int("n_trials", n_trials, minimum=0)
    return [_first_word(child) for child in np.random.SeedSequence(root_seed).spawn(n_trials)]


def _seed_of(root_seed: int, index: int) -> int:
    """Trial ``index``'s seed, without spawning the children before it."""
    return _first_word(np.random.SeedSequence(root_seed, spawn_key=(index,)))


def _first_word(sequence: np.random.SeedSequence) -> int:
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def _check_int(name: str, value: Any, *, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")


# --------------------------------------------------------------------------- JSON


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


def _dumps(value: Any, **kwargs: Any) -> str:
    return json.dumps(value, sort_keys=True, allow_nan=False, **kwargs)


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
    return _fields_hash(name, config_to_dict(config))


def _fields_hash(name: str, fields: Mapping[str, Any]) -> str:
    """:func:`config_hash` of a config's fields as stored in ``config.json``."""
    fields = {k: v for k, v in fields.items() if k not in _HASH_EXCLUDED}
    text = _dumps({"experiment": name, "config": fields}, separators=(",", ":"))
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


def _write_json(path: pathlib.Path, value: Any) -> None:
    """Write ``value`` as indented JSON with sorted keys, atomically."""
    _write_atomic(path, (_dumps(value, indent=2) + "\n").encode())


def _write_atomic(path: pathlib.Path, data: bytes) -> None:
    """Write ``data`` beside ``path``, make it durable, rename it over ``path``: a kill or a
    full disk at any moment leaves the old file or the new one, never a part."""
    write_atomic(path, lambda handle: handle.write(data))


# --------------------------------------------------------------------------- trials.jsonl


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


def _append_record(handle: Any, record: dict) -> None:
    """Append one record as a line and make it durable before returning; if the write
    fails (a full disk), cut what part of the line was written, so the file never holds a
    partial record, and re-raise.

    ``handle`` is unbuffered (``open(path, "ab", buffering=0)``): no part of a failed line
    waits in a buffer to be written later.
    """
    data = memoryview((_dumps(record, separators=(",", ":")) + "\n").encode())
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


@contextlib.contextmanager
def _exclusive_lock(out_dir: pathlib.Path) -> Iterator[None]:
    """Hold an exclusive lock on ``out_dir`` so two runs never share one ``trials.jsonl``."""
    if fcntl is None:  # pragma: no cover
        yield
        return
    try:
        handle = open(out_dir / LOCK_FILE, "w")  # noqa: SIM115 - closed below
    except OSError as err:
        raise _output_dir_error(out_dir, err) from err
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunLockedError(
                f"out_dir {out_dir} is in use by another run; wait for it or choose another out_dir"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


# --------------------------------------------------------------------------- progress


def _accepts_progress(fn: Callable) -> bool:
    """Whether ``fn`` takes a ``progress`` keyword (or ``**kwargs``)."""
    try:
        parameters = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    keyword = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return any(
        (p.name == "progress" and p.kind in keyword) or p.kind is inspect.Parameter.VAR_KEYWORD
        for p in parameters
    )


class _Progress:
    """The ``progress(done, total)`` a trial gets: it forwards the first report, the last
    (``done >= total``) and at most one per :data:`PROGRESS_INTERVAL` in between to
    ``send(index, done, total)``, so a trial may call it as often as it likes."""

    def __init__(self, index: int, send: Callable[[int, int, int], None] | None) -> None:
        self.index = index
        self.send = send
        self.last = -math.inf

    def __call__(self, done: int, total: int) -> None:
        if self.send is None:
            return
        now = time.monotonic()
        if done >= total or now - self.last >= PROGRESS_INTERVAL:
            self.last = now
            self.send(self.index, int(done), int(total))


def _postfix(running: Mapping[int, tuple[int, int]], shown: int = 3) -> str:
    items = sorted(running.items())
    text = ", ".join(f"trial {i}: {done}/{total}" for i, (done, total) in items[:shown])
    return text + (f" (+{len(items) - shown} more)" if len(items) > shown else "")


# --------------------------------------------------------------------------- executing trials


def _timed_trial(
    fn: Callable[..., dict],
    config: Any,
    seed: int,
    index: int = 0,
    send: Callable[[int, int, int], None] | None = None,
) -> tuple[dict, float]:
    """Run one trial and convert its result (in whichever process the backend runs it).

    ``send(index, done, total)`` is where its progress reports go (throttled by
    :class:`_Progress`; None: nowhere); a ``run_trial`` that does not take ``progress`` is
    called as ``fn(config, seed)``.

    BLAS is limited to one thread inside a trial, on every backend: trials run in parallel
    across processes, and the small matrices of most experiments run up to ten times slower
    when OpenBLAS spreads each product over threads (measured: 1000 x 40 Gram matrices).
    """
    kwargs = {}
    if _accepts_progress(fn):
        kwargs["progress"] = _Progress(index, send)
    _keep_freed_memory()
    start = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        result = fn(config, seed, **kwargs)
    if not isinstance(result, Mapping):
        raise TypeError(f"run_trial must return a dict, got {type(result).__name__}")
    return to_json_value(result), time.perf_counter() - start


@functools.cache
def _keep_freed_memory() -> None:
    """Let glibc's malloc keep freed memory in this process for reuse (glibc only).

    By default glibc serves a block above a moving threshold (128 KB to 32 MB) with fresh
    ``mmap`` pages and hands the heap's free top back to the kernel, so a numpy temporary
    of a few MB made at every simulation step is zero-filled by the kernel each time: in
    ``fig10_4`` (GP predictions for 1,000 rows per model step) a third of the CPU time was
    system time in page faults. Fixed thresholds (blocks up to 32 MB from the heap, up to
    128 MB of free heap kept) remove those faults. No effect on any result.
    """
    if sys.platform != "linux":
        return
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-3, 32 << 20)  # M_MMAP_THRESHOLD
        libc.mallopt(-1, 128 << 20)  # M_TRIM_THRESHOLD
    except (OSError, AttributeError):
        pass  # not glibc (e.g. musl): its allocator, its defaults


def _failure(index: int, seed: int, error: BaseException) -> TrialFailure:
    text = "".join(traceback.format_exception(type(error), error, error.__traceback__))
    cause = error.__cause__
    if cause is not None and (
        isinstance(cause, RemoteTraceback) or type(cause).__name__ == "_RemoteTraceback"
    ):
        text = str(cause) + text  # the worker's traceback (concurrent.futures, Ray)
    return TrialFailure(index, seed, f"{type(error).__name__}: {error}", text, error)


def run_trials(
    fn: Callable[..., dict],
    config: Any,
    seeds: Sequence[int],
    *,
    indices: Sequence[int] | None = None,
    workers: int = 1,
    on_result: Callable[[int, int, dict, float], None] | None = None,
    progress: bool = True,
    desc: str | None = None,
    initial: int = 0,
    on_progress: Callable[[int, int, int], None] | None = None,
    backend: str | Backend | None = None,
    address: str | None = None,
) -> dict[int, dict]:
    """Run ``fn(config, seed)`` for each seed, serially, in a process pool or on Ray.

    Parameters
    ----------
    fn : callable
        ``fn(config, seed) -> dict``, e.g. an experiment's ``run_trial``; if it takes a
        ``progress`` keyword it is called as ``fn(config, seed, progress=progress)`` (see
        the module docstring). On the process and Ray backends it must be a module-level
        function of a module the workers can import.
    config : object
        Passed to every call (pickled to the workers).
    seeds : sequence of int
        One seed per trial.
    indices : sequence of int, optional
        The trial index of each seed; defaults to ``0 .. len(seeds) - 1``.
    workers : int
        The process pool's size: 1 runs in this process (unless ``backend`` says
        otherwise), more uses a "spawn" process pool of that many workers.
    on_result : callable, optional
        ``on_result(index, seed, result, seconds)``, called in this process as each trial
        finishes (in completion order), with the result already converted to JSON values.
    progress : bool
        Show a tqdm progress bar on stderr; the trials' own progress reports appear after
        it (``trial 3: 420/1000``).
    desc : str, optional
        The progress bar's label.
    initial : int
        Trials already done, shown on the bar (its total is ``initial + len(seeds)``).
    on_progress : callable, optional
        ``on_progress(index, done, total)``, called in this process with each progress
        report that reaches it (throttled, the last one always), before the trial's
        ``on_result``.
    backend : {"serial", "process", "ray"} or statrl_drake.backends.Backend, optional
        Where the trials run (:mod:`statrl_drake.backends`); None: ``"serial"`` for
        ``workers == 1`` or a single trial, else ``"process"``.
    address : str, optional
        The Ray cluster to run on (``backend="ray"`` only; None: ``RAY_ADDRESS`` if set,
        else a local cluster started for the call).

    Returns
    -------
    dict of int to dict
        The results by trial index, in index order.

    Raises
    ------
    TrialError
        After every trial has run, if any raised; it names each failed index and seed.
    """
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        check_config(config)  # the check run_experiment and load_run make
    indices = list(range(len(seeds))) if indices is None else list(indices)
    if len(indices) != len(seeds):
        raise ValueError(f"indices has {len(indices)} entries, expected {len(seeds)} like seeds")
    _check_int("workers", workers, minimum=1)
    jobs = list(zip(indices, (int(seed) for seed in seeds), strict=True))
    if backend is None and len(jobs) <= 1:
        backend = "serial"
        workers = 1
    executor = make_backend(backend, workers, address)
    if isinstance(executor, ProcessBackend) and getattr(fn, "__module__", None) == "__main__":
        raise ValueError(
            "fn is defined in __main__, which spawned workers cannot import; "
            "put it in an importable module or use workers=1"
        )
    bar = tqdm(
        total=initial + len(jobs),
        initial=initial,
        desc=desc,
        unit="trial",
        file=sys.stderr,
        disable=not progress,
        dynamic_ncols=True,
    )
    results: dict[int, dict] = {}
    failures: list[TrialFailure] = []
    running: dict[int, tuple[int, int]] = {}
    finished: set[int] = set()

    def report(index: int, done: int, total: int) -> None:
        if index in finished:  # a report that was overtaken by the trial's end
            return
        running[index] = (done, total)
        if on_progress is not None:
            on_progress(index, done, total)
        bar.set_postfix_str(_postfix(running))

    def finish(index: int, seed: int, outcome: tuple[dict, float] | BaseException) -> None:
        finished.add(index)
        if running.pop(index, None) is not None:
            bar.set_postfix_str(_postfix(running), refresh=False)
        if isinstance(outcome, BaseException):
            failures.append(_failure(index, seed, outcome))
            bar.write(
                f"statrl: trial {index} (seed {seed}) failed: {failures[-1].error}", file=sys.stderr
            )
        else:
            results[index] = outcome[0]
            if on_result is not None:
                on_result(index, seed, *outcome)
        bar.update(1)

    wants = (progress or on_progress is not None) and _accepts_progress(fn)
    task = functools.partial(_timed_trial, fn, config)
    with bar:
        executor.run(task, jobs, finish, report if wants else None)
    if failures:
        error = TrialError(failures)
        raise error from error.failures[0].exception
    return dict(sorted(results.items()))


# --------------------------------------------------------------------------- experiments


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
    missing = [attr for attr in _REQUIRED if not hasattr(module, attr)]
    if missing:
        raise ExperimentProtocolError(
            f"experiment module {module.__name__} lacks {', '.join(missing)}; see the protocol "
            "in statrl_drake.runner"
        )
    return module


def experiment_name(module: ModuleType) -> str:
    """The experiment's ``NAME``, or its module's last name."""
    return str(getattr(module, "NAME", module.__name__.rsplit(".", 1)[-1]))


def _make_config(
    module: ModuleType,
    config: Any,
    quick: bool,
    n_trials: int | None,
    overrides: dict[str, Any] | None = None,
) -> Any:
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
        _check_int("n_trials", n_trials, minimum=1)
        if not hasattr(config, "n_trials"):
            raise TypeError(f"{module.__name__}.Config has no n_trials field to set")
        config = dataclasses.replace(config, n_trials=int(n_trials))
    if not hasattr(config, "n_trials"):
        raise TypeError(f"{module.__name__}.Config has no n_trials field; pass n_trials")
    check_config(config)  # the check load_run and run_trials make too
    return config


def _check_resume(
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

    Records under the hash ``equivalent`` (that of a stored config which, completed with
    the defaults of the fields added since, is this run's) count as this run's."""
    for index, record in sorted(records.items()):
        if record["config_hash"] not in (digest, equivalent):
            diff = _config_diff(config_path, config, config_class)
            raise ResumeMismatchError(
                f"{config_path.parent / TRIALS_FILE} holds trials of another config (hash "
                f"{record['config_hash']}, this run's is {digest}){diff}; "
                "rerun with fresh=True (--fresh) to discard them, or choose another out_dir"
            )
        expected = seeds[index] if index < len(seeds) else _seed_of(root_seed, index)
        if record["seed"] != expected:
            raise ResumeMismatchError(
                f"{config_path.parent / TRIALS_FILE} trial {index} has seed {record['seed']}, "
                f"but root_seed={root_seed} gives {expected}: it was written with another root "
                "seed; rerun with fresh=True (--fresh) or choose another out_dir"
            )
    return {index: record for index, record in records.items() if index < len(seeds)}


def _stored_fields(config_path: pathlib.Path) -> dict | None:
    """The config fields of a previous run's ``config.json``; None if it is unreadable."""
    try:
        fields = loads_json(config_path.read_bytes())["config"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return fields if isinstance(fields, dict) else None


def _equivalent_hash(
    config_path: pathlib.Path, name: str, digest: str, config_class: type
) -> str | None:
    """The hash the trials of the stored config carry, if that config lacks only fields
    added since and, completed with their defaults, is this run's config (hash ``digest``)."""
    stored = _stored_fields(config_path)
    if stored is None:
        return None
    try:
        completed = complete_config_fields(stored, config_class)
        if completed == stored or _fields_hash(name, completed) != digest:
            return None
        return _fields_hash(name, stored)
    except (TypeError, ValueError):
        return None


def _restamp_trials(trials_path: pathlib.Path, old: str, new: str) -> None:
    """Rewrite ``trials.jsonl`` (atomically) with the records under hash ``old`` under
    ``new``: trials of a stored config completed with defaults become this config's."""
    lines = []
    for raw in trials_path.read_bytes().split(b"\n"):
        if raw.strip():
            record = json.loads(raw)
            if record["config_hash"] == old:
                record["config_hash"] = new
            raw = _dumps(record, separators=(",", ":")).encode()
        lines.append(raw)
    _write_atomic(trials_path, b"\n".join(lines))


def _config_diff(config_path: pathlib.Path, config: dict, config_class: type | None = None) -> str:
    """``"; fields differ: a: 1 -> 2"`` from the previous ``config.json``, if readable; a
    field it lacks counts as ``config_class``'s default."""
    old = _stored_fields(config_path)
    if old is None:
        return ""
    if config_class is not None:
        old = complete_config_fields(old, config_class)
    keys = sorted((set(old) | set(config)) - _HASH_EXCLUDED)
    diffs = [
        f"{k}: {old.get(k)!r} -> {config.get(k)!r}" for k in keys if old.get(k) != config.get(k)
    ]
    return "; fields differ: " + ", ".join(diffs) if diffs else ""


def _paths(out_dir: pathlib.Path) -> tuple[pathlib.Path, pathlib.Path, pathlib.Path]:
    return out_dir / TRIALS_FILE, out_dir / SUMMARY_FILE, out_dir / CONFIG_FILE


def _checked_paths(paths: Any, what: str) -> list[pathlib.Path]:
    if paths is None:
        return []
    paths = [pathlib.Path(path) for path in paths]
    missing = [str(path) for path in paths if not path.exists()]
    if missing:
        raise FileNotFoundError(f"{what} returned paths that do not exist: {', '.join(missing)}")
    return paths


def run_experiment(
    module_or_name: ModuleType | str,
    config: Any = None,
    *,
    out_dir: os.PathLike | str,
    n_trials: int | None = None,
    root_seed: int = 0,
    workers: int = 1,
    quick: bool = False,
    progress: bool = True,
    fresh: bool = False,
    overrides: dict[str, Any] | None = None,
    backend: str | Backend | None = None,
    address: str | None = None,
) -> RunResult:
    """Run an experiment's trials into ``out_dir``, resuming, then summarise and plot.

    Parameters
    ----------
    module_or_name : module or str
        The experiment module, or its registered name or dotted module path.
    config : Config, optional
        The experiment's config; defaults to ``Config()`` (the book's full protocol).
    out_dir : path-like
        Where ``trials.jsonl``, ``config.json``, ``summary.json`` and the figures go; created if
        missing. Trials already in its ``trials.jsonl`` are reused.
    n_trials : int, optional
        Overrides ``config.n_trials``.
    root_seed : int
        The run's root seed; trial seeds are derived from it (see :func:`trial_seeds`).
    workers : int
        1 runs serially; more runs trials in a spawn process pool.
    backend : {"serial", "process", "ray"} or statrl_drake.backends.Backend, optional
        Where the trials run (:mod:`statrl_drake.backends`); None: serial for one worker,
        else the process pool. The results are the same on every backend.
    address : str, optional
        The Ray cluster for ``backend="ray"`` (``"auto"``, ``"HOST:PORT"``,
        ``"ray://HOST:10001"``); None: ``RAY_ADDRESS`` if set, else a local cluster started
        for the run (bound to 127.0.0.1, every core of this machine).
    quick : bool
        Apply ``config.quick()`` first (then ``overrides`` and ``n_trials``, if given).
    overrides : dict, optional
        Config fields to change (:func:`apply_overrides`), e.g. ``{"n_iterations": 50}``.
    progress : bool
        Show a progress bar and print where the outputs went.
    fresh : bool
        Discard ``trials.jsonl`` and ``summary.json`` in ``out_dir`` and start over.

    Returns
    -------
    RunResult

    Raises
    ------
    ConfigError
        If the config or an override holds a value JSON cannot (infinity, NaN), before
        ``out_dir`` is created.
    OutputDirError
        If ``out_dir`` is a file or cannot be created or written, before any trial runs.
    RunLockedError
        If another run holds ``out_dir``.
    TrialsFileError
        If ``trials.jsonl`` is damaged (it is left as it is).
    ResumeMismatchError
        If ``out_dir`` holds trials of another config or root seed (and ``fresh`` is False).
    TrialError
        If a trial raised; the finished trials stay in ``trials.jsonl``.
    statrl_drake.backends.BackendError
        For ``backend="ray"`` without Ray installed, or a Ray cluster that cannot be
        reached, before ``out_dir`` is created.
    """
    start = time.perf_counter()
    if not str(out_dir).strip():
        raise OutputDirError("out_dir is empty; name a directory (--out)")
    module = load_experiment(module_or_name)
    name = experiment_name(module)
    config = _make_config(module, config, quick, n_trials, overrides)
    _check_int("root_seed", root_seed, minimum=0)
    _check_int("workers", workers, minimum=1)
    executor = make_backend(backend, workers, address)
    root_seed = int(root_seed)
    out_dir = pathlib.Path(out_dir)
    seeds = trial_seeds(root_seed, config.n_trials)
    try:  # everything about the config is checked before anything is created
        digest = config_hash(name, config)
        fields = config_to_dict(config)
    except (ValueError, TypeError) as err:
        raise ConfigError(str(err)) from err
    with executor.session():  # a Ray cluster is reached before anything is written
        return _run_into(
            module,
            config,
            name,
            out_dir,
            seeds,
            digest,
            fields,
            root_seed,
            quick,
            fresh,
            executor if backend is not None else None,
            executor,
            progress,
            start,
        )


def _run_into(
    module: ModuleType,
    config: Any,
    name: str,
    out_dir: pathlib.Path,
    seeds: list[int],
    digest: str,
    fields: dict,
    root_seed: int,
    quick: bool,
    fresh: bool,
    chosen: Backend | None,
    executor: Backend,
    progress: bool,
    start: float,
) -> RunResult:
    """:func:`run_experiment` once its arguments are checked."""
    trials_path, summary_path, config_path = _paths(out_dir)
    _check_out_dir(out_dir, fresh)
    _make_out_dir(out_dir)
    with _exclusive_lock(out_dir):  # held until the last output is in place
        try:
            _check_out_dir(out_dir, fresh)  # again, now that no other run can change it
            _remove_staging(out_dir)
            outputs = _noted_outputs(out_dir)
            if fresh:
                for path in (trials_path, summary_path, *outputs):
                    path.unlink(missing_ok=True)
                outputs = []
            stored = read_trials(trials_path, repair=True)
            equivalent = None
            if any(record["config_hash"] != digest for record in stored.values()):
                equivalent = _equivalent_hash(config_path, name, digest, type(config))
            done = _check_resume(
                stored, digest, seeds, config_path, fields, root_seed, equivalent, type(config)
            )
            if equivalent is not None and any(
                record["config_hash"] == equivalent for record in stored.values()
            ):
                _restamp_trials(trials_path, equivalent, digest)
                for record in stored.values():
                    record["config_hash"] = digest
            run_config = {
                "experiment": name,
                "module": module.__name__,
                "config": fields,
                "config_hash": digest,
                "root_seed": root_seed,
                "quick": quick,
                "outputs": sorted(str(p.relative_to(out_dir)) for p in outputs),
            }
            _write_json(config_path, run_config)
            handle = open(trials_path, "ab", buffering=0)  # noqa: SIM115 - closed by _run_missing
        except OSError as err:
            raise _output_dir_error(out_dir, err) from err
        # Like run_trials: a backend picked from ``workers`` runs a single trial in here.
        todo = [index for index in range(len(seeds)) if index not in done]
        if chosen is None and len(todo) <= 1:
            executor = SerialBackend()
        _run_missing(module, config, seeds, done, digest, handle, trials_path, executor, progress)
        trials = [done[i]["result"] for i in range(config.n_trials)]
        meta = {
            "experiment": name,
            "module": module.__name__,
            "n_trials": config.n_trials,
            "root_seed": root_seed,
            "quick": quick,
            "config_hash": digest,
            "trial_seconds": round(sum(float(r.get("seconds", 0)) for r in done.values()), 3),
            "version": _version(),
        }
        resumed = len(todo) < len(seeds)
        with _stored_trial_errors(resumed, trials_path, name, "summarize"):
            summary = _summarize(module, config, trials, meta, start)
        with _disk_errors(out_dir):
            _write_json(summary_path, summary)
            with _stored_trial_errors(resumed, trials_path, name, "plot"):
                figures = _write_outputs(module.plot, "plot", (config, trials, summary), out_dir)
            extra = getattr(module, "artifacts", None)
            artifacts = []
            if extra is not None:
                with _stored_trial_errors(resumed, trials_path, name, "artifacts"):
                    args = (config, trials, summary)
                    artifacts = _write_outputs(extra, "artifacts", args, out_dir)
            _note_outputs(out_dir, run_config, figures + artifacts)
    result = RunResult(
        out_dir, summary, trials, figures, artifacts, trials_path, summary_path, config_path, seeds
    )
    if progress:
        print(format_report(result))
    return result


def _run_missing(
    module: ModuleType,
    config: Any,
    seeds: list[int],
    done: dict[int, dict],
    digest: str,
    handle: Any,
    trials_path: pathlib.Path,
    executor: Backend,
    progress: bool,
) -> None:
    """Run the trials not in ``done``, appending each to ``handle`` (``trials.jsonl``, open
    for appending; closed here) as it finishes."""
    todo = [index for index in range(len(seeds)) if index not in done]
    with handle:

        def record(index: int, seed: int, result: dict, seconds: float) -> None:
            line = {
                "index": index,
                "seed": seed,
                "config_hash": digest,
                "seconds": round(seconds, 6),
                "result": result,
            }
            try:
                _append_record(handle, line)
            except OSError as err:  # a full disk: stop the run, keep what is recorded
                raise OutputDirError(
                    f"cannot write to {trials_path}: {err.strerror or err}; trial {index} is "
                    "not recorded, the trials recorded before it are kept: free space and "
                    "rerun to resume"
                ) from err
            # Read back through JSON, so a fresh run hands summarize what a resumed one would.
            done[index] = json.loads(_dumps(line))

        try:
            run_trials(
                module.run_trial,
                config,
                [seeds[i] for i in todo],
                indices=todo,
                backend=executor,
                on_result=record,
                progress=progress,
                desc=experiment_name(module),
                initial=len(done),
            )
        except TrialError as error:
            raise TrialError(error.failures, where=str(trials_path)) from error.__cause__


def _output_dir_error(out_dir: pathlib.Path, err: OSError) -> OutputDirError:
    if isinstance(err, FileExistsError | NotADirectoryError):
        files = [p for p in (out_dir, *out_dir.parents) if p.exists() and not p.is_dir()]
        blocker = files[0] if files else err.filename
        what = f"out_dir {out_dir} is not a directory ({blocker} is a file)"
    else:
        what = f"cannot write to out_dir {out_dir}: {err.strerror or err}"
    return OutputDirError(f"{what}; choose another out_dir (--out)")


def _make_out_dir(out_dir: pathlib.Path) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise _output_dir_error(out_dir, err) from err


def _remove_staging(out_dir: pathlib.Path) -> None:
    """Remove staging directories left by a run killed while writing its outputs: those
    holding the runner's mark, and empty ones (killed before the mark); a folder of the
    user's that happens to share the prefix is left alone."""
    for stale in out_dir.glob(STAGING_PREFIX + "*"):
        if (stale / STAGING_MARK).is_file():
            shutil.rmtree(stale, ignore_errors=True)
        elif stale.is_dir():
            with contextlib.suppress(OSError):
                stale.rmdir()  # only if empty


@contextlib.contextmanager
def _stored_trial_errors(
    resumed: bool, trials_path: pathlib.Path, name: str, what: str
) -> Iterator[None]:
    """An error of ``summarize``, ``plot`` or ``artifacts`` on trials read back from
    ``trials.jsonl`` is :class:`TrialsFileError`: a stored result is data (damaged, edited or
    written by another version of the experiment). On trials all computed in this run the
    error is a bug of the experiment's and propagates as it is."""
    try:
        yield
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as err:
        if not resumed or isinstance(err, ConfigError | TrialsFileError):
            raise
        text = f"{err.args[0]!r} is missing" if isinstance(err, KeyError) else str(err)
        raise TrialsFileError(
            f"{trials_path}: {name}'s {what} fails on the trials read back from it "
            f"({type(err).__name__}: {text}); they may be damaged or written by another "
            "version of the experiment: rerun with fresh=True (--fresh) to recompute them"
        ) from err


@contextlib.contextmanager
def _disk_errors(out_dir: pathlib.Path) -> Iterator[None]:
    """A full disk (or quota) while the outputs are written is :class:`OutputDirError`,
    one line; the trials are all in ``trials.jsonl`` by then, so a rerun only rewrites the
    outputs."""
    try:
        yield
    except OutputDirError:
        raise
    except OSError as err:
        if err.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EROFS):
            raise
        raise OutputDirError(
            f"cannot write to out_dir {out_dir}: {err.strerror or err}; every trial is kept "
            "in trials.jsonl: free space and rerun to write the summary and figures"
        ) from err


# What the runner writes in a run directory besides config.json, trials.jsonl, summary.json
# and the lock: the outputs it lists in config.json's "outputs" (figures, artifacts: what
# --fresh removes) and staging directories holding its mark.
STAGING_MARK = ".statrl-staging"


def _noted_outputs(out_dir: pathlib.Path) -> list[pathlib.Path]:
    """The outputs ``config.json`` lists that are still there: only regular files inside
    ``out_dir`` other than the run's own files, whatever the list (data too) says."""
    stored = _read_json_or_none(out_dir / CONFIG_FILE)
    names = stored.get("outputs") if isinstance(stored, dict) else None
    if not isinstance(names, list):
        return []
    root = out_dir.resolve()
    found = []
    for name in names:
        if not isinstance(name, str) or not name or name in _RUN_FILES:
            continue
        relative = pathlib.PurePath(name)
        path = out_dir / relative
        if relative.is_absolute() or ".." in relative.parts or path.is_symlink():
            continue
        if path.is_file() and path.resolve().is_relative_to(root):
            found.append(path)
    return found


def _note_outputs(out_dir: pathlib.Path, run_config: dict, paths: Sequence[pathlib.Path]) -> None:
    """Add the files of ``paths`` that lie in ``out_dir`` to ``config.json``'s outputs."""
    root = out_dir.resolve()
    names = set(run_config["outputs"])
    for path in paths:
        full = pathlib.Path(path).resolve()
        if full.is_relative_to(root) and full != root:
            names.add(str(full.relative_to(root)))
    if names != set(run_config["outputs"]):
        run_config["outputs"] = sorted(names)
        _write_json(out_dir / CONFIG_FILE, run_config)


_RUN_FILES = (CONFIG_FILE, TRIALS_FILE, SUMMARY_FILE, LOCK_FILE)


def _check_out_dir(out_dir: pathlib.Path, fresh: bool) -> None:
    """Refuse an ``out_dir`` the runner would overwrite files of the user's in: a
    ``config.json`` or ``summary.json`` that is not a run's, or, in a directory that is not
    a run, any file the runner did not write (unless ``fresh``: then the runner writes
    beside them and removes only its own files)."""
    try:
        entries = sorted(out_dir.iterdir()) if out_dir.is_dir() else []
    except OSError as err:
        raise _output_dir_error(out_dir, err) from err
    if not entries:
        return
    config_path, summary_path = out_dir / CONFIG_FILE, out_dir / SUMMARY_FILE
    for path, ours in ((config_path, _is_run_config), (summary_path, _is_run_summary)):
        if path.exists() and not ours(path):
            raise OutputDirError(
                f"{path} was not written by statrl (it is not a run's {path.name}); statrl "
                "does not overwrite files it did not write: move it, or choose another "
                "out_dir (--out)"
            )
    if config_path.exists():
        return
    trials_path = out_dir / TRIALS_FILE
    foreign = [p.name for p in entries if not _written_by_runner(p, trials_path)]
    if TRIALS_FILE in foreign:  # a file the runner would append to, or remove with --fresh
        raise OutputDirError(
            f"{trials_path} was not written by statrl (it holds no trial records); statrl "
            "does not overwrite files it did not write: move it, or choose another out_dir "
            "(--out)"
        )
    if foreign and not fresh:
        shown = ", ".join(foreign[:5])
        shown += f" and {len(foreign) - 5} more" if len(foreign) > 5 else ""
        raise OutputDirError(
            f"out_dir {out_dir} is not a run directory and holds files statrl did not write "
            f"({shown}); choose a new or empty out_dir (--out), or rerun with fresh=True "
            "(--fresh) to write beside them (it removes only what statrl writes)"
        )


def _is_run_config(path: pathlib.Path) -> bool:
    stored = _read_json_or_none(path)
    return (
        isinstance(stored, dict)
        and isinstance(stored.get("config"), dict)
        and isinstance(stored.get("config_hash"), str)
        and isinstance(stored.get("experiment"), str)
    )


def _is_run_summary(path: pathlib.Path) -> bool:
    summary = _read_json_or_none(path)
    return isinstance(summary, dict) and isinstance(summary.get("meta"), dict)


def _read_json_or_none(path: pathlib.Path) -> Any:
    try:
        return loads_json(path.read_bytes())
    except (OSError, ValueError):
        return None


def _written_by_runner(path: pathlib.Path, trials_path: pathlib.Path) -> bool:
    """Whether a file of a directory without ``config.json`` is one the runner writes."""
    name = path.name
    if name in (LOCK_FILE, SUMMARY_FILE):
        return True  # summary.json was checked to be a run's
    if path == trials_path:
        try:
            return bool(read_trials(trials_path)) or trials_path.stat().st_size == 0
        except (TrialsFileError, OSError):
            return False
    if name.startswith(STAGING_PREFIX) and path.is_dir():
        return (path / STAGING_MARK).is_file() or not any(path.iterdir())
    return name.startswith(".") and name.endswith(".tmp")  # an atomic write cut short


def _write_outputs(
    write: Callable, what: str, args: tuple, out_dir: pathlib.Path
) -> list[pathlib.Path]:
    """Call ``write(*args, staging)`` (an experiment's ``plot`` or ``artifacts``) with a
    fresh staging directory inside ``out_dir``, then move every file it wrote to the same
    place in ``out_dir`` with ``os.replace``: an output is replaced whole or not at all, and
    a ``write`` that fails or is killed half way leaves the previous outputs as they were.

    Returns the paths ``write`` returned, moved to ``out_dir``.
    """
    staging = pathlib.Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out_dir))
    try:
        mark = staging / STAGING_MARK
        mark.touch()  # so that a later run knows this directory is the runner's to remove
        paths = _checked_paths(write(*args, staging), what)
        root = staging.resolve()
        resolved = [path.resolve() for path in paths]
        for source in sorted(p for p in staging.rglob("*") if not p.is_dir() and p != mark):
            target = out_dir / source.relative_to(staging)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(source, target)
        return [
            out_dir / full.relative_to(root) if full.is_relative_to(root) else path
            for path, full in zip(paths, resolved, strict=True)
        ]
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _summarize(
    module: ModuleType, config: Any, trials: list[dict], meta: dict, start: float
) -> dict:
    summary = module.summarize(config, trials)
    if not isinstance(summary, Mapping):
        raise TypeError(
            f"{module.__name__}.summarize must return a dict, got {type(summary).__name__}"
        )
    if "meta" in summary:
        raise ValueError(f"{module.__name__}.summarize returned a 'meta' key; it is reserved")
    summary = to_json_value(summary, "summary")
    summary["meta"] = dict(meta, elapsed_seconds=round(time.perf_counter() - start, 3))
    return summary


def _version() -> str:
    from statrl_drake import __version__

    return __version__


def format_report(result: RunResult) -> str:
    """Lines telling where a run's summary, figures and artifacts went."""
    meta = result.summary.get("meta", {})
    lines = [
        f"{meta.get('experiment', 'experiment')}: {len(result.trials)} "
        f"trial{'' if len(result.trials) == 1 else 's'} in {result.out_dir}",
        f"  summary:  {result.summary_path}",
    ]
    lines += [f"  figure:   {path}" for path in result.figures]
    lines += [f"  artifact: {path}" for path in result.artifacts]
    return "\n".join(lines)
