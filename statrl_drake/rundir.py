"""A run directory: the files the runner writes there, its lock, and whose files are whose.

Files in a run's ``out_dir``
----------------------------
``trials.jsonl``
    One line per finished trial (:mod:`statrl_drake.records`). On a rerun into the same
    directory the trials already there are loaded, not recomputed: kill a run half way,
    rerun it, and nothing is lost and nothing is computed twice. Lines written under a
    different config hash or root seed refuse the rerun
    (:class:`~statrl_drake.protocol.ResumeMismatchError`, see :mod:`statrl_drake.protocol`);
    pass ``fresh=True`` (``--fresh``) to start over. Lines for trials beyond ``n_trials``
    are kept on disk and left out of the summary.
``config.json``
    The experiment, module, full config, config hash, root seed, ``quick`` flag and the
    ``outputs`` (figures, artifacts) the runs into this directory wrote, which ``--fresh``
    removes.
``summary.json``
    ``summarize``'s dict with sorted keys plus ``"meta"``: experiment, module, n_trials,
    root_seed, quick, config_hash, elapsed_seconds (wall time of this invocation),
    trial_seconds (summed over all trials, resumed ones included) and version.

A run holds an exclusive lock on ``out_dir`` (``.lock``, :func:`exclusive_lock`) from before
it reads ``trials.jsonl`` until its last figure or artifact is in place, so two runs
(``--fresh`` included) never interleave. ``config.json`` and ``summary.json`` are written to
a temporary file beside them and renamed over them (:func:`write_json`), figures and
artifacts staged (:func:`write_outputs`): a kill at any moment leaves each output old or
new, never truncated.

An existing ``out_dir`` is used only if it is empty or a run directory (its ``config.json``
is a run's); one holding files the runner did not write is refused (:class:`OutputDirError`,
:func:`check_out_dir`) unless ``fresh=True``, which writes beside them and removes only the
runner's own files (``trials.jsonl``, ``summary.json``, the listed outputs). A
``config.json``, ``summary.json`` or ``trials.jsonl`` that is not a run's is never
overwritten or removed, with ``fresh`` or without. A full disk while a trial's record is
written cuts the partial line off again and ends the run with :class:`OutputDirError` (the
trials recorded before are kept; rerun to resume); an ``out_dir`` that is a file or cannot be
created or written raises :class:`OutputDirError` before any trial runs.
"""

from __future__ import annotations

import contextlib
import errno
import os
import pathlib
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from statrl_drake._files import dumps_json, loads_json, write_atomic
from statrl_drake.records import TRIALS_FILE, TrialsFileError, read_trials

try:  # POSIX only; elsewhere runs are simply not locked.
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

__all__ = [
    "CONFIG_FILE",
    "SUMMARY_FILE",
    "OutputDirError",
    "RunLockedError",
    "check_out_dir",
    "exclusive_lock",
    "write_outputs",
]

SUMMARY_FILE = "summary.json"
"""The name of a run directory's summary."""
CONFIG_FILE = "config.json"
"""The name of a run directory's config, root seed and list of outputs."""
LOCK_FILE = ".lock"
STAGING_PREFIX = ".staging-"
# What the runner writes in a run directory besides config.json, trials.jsonl, summary.json
# and the lock: the outputs it lists in config.json's "outputs" (figures, artifacts: what
# --fresh removes) and staging directories holding its mark.
STAGING_MARK = ".statrl-staging"
RUN_FILES = (CONFIG_FILE, TRIALS_FILE, SUMMARY_FILE, LOCK_FILE)


class RunLockedError(RuntimeError):
    """Another run holds ``out_dir``."""


class OutputDirError(OSError):
    """``out_dir`` cannot be used: it is a file, or it cannot be created or written."""


def paths(out_dir: pathlib.Path) -> tuple[pathlib.Path, pathlib.Path, pathlib.Path]:
    """``trials.jsonl``, ``summary.json`` and ``config.json`` of ``out_dir``."""
    return out_dir / TRIALS_FILE, out_dir / SUMMARY_FILE, out_dir / CONFIG_FILE


def write_json(path: pathlib.Path, value: Any) -> None:
    """Write ``value`` as indented JSON with sorted keys, atomically: a kill or a full disk
    at any moment leaves the old file or the new one, never a part."""
    data = (dumps_json(value, indent=2) + "\n").encode()
    write_atomic(path, lambda handle: handle.write(data))


# --------------------------------------------------------------------------- the lock


@contextlib.contextmanager
def exclusive_lock(out_dir: pathlib.Path) -> Iterator[None]:
    """Hold an exclusive lock on ``out_dir`` so two runs never share one ``trials.jsonl``.

    Raises
    ------
    RunLockedError
        If another run holds it.
    OutputDirError
        If the lock file cannot be created.
    """
    if fcntl is None:  # pragma: no cover
        yield
        return
    try:
        handle = open(out_dir / LOCK_FILE, "w")  # noqa: SIM115 - closed below
    except OSError as err:
        raise output_dir_error(out_dir, err) from err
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


# --------------------------------------------------------------------------- errors


def output_dir_error(out_dir: pathlib.Path, err: OSError) -> OutputDirError:
    """The :class:`OutputDirError` for an ``OSError`` met creating or writing ``out_dir``."""
    if isinstance(err, FileExistsError | NotADirectoryError):
        files = [p for p in (out_dir, *out_dir.parents) if p.exists() and not p.is_dir()]
        blocker = files[0] if files else err.filename
        what = f"out_dir {out_dir} is not a directory ({blocker} is a file)"
    else:
        what = f"cannot write to out_dir {out_dir}: {err.strerror or err}"
    return OutputDirError(f"{what}; choose another out_dir (--out)")


def make_out_dir(out_dir: pathlib.Path) -> None:
    """Create ``out_dir`` (and its parents); :class:`OutputDirError` if that fails."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise output_dir_error(out_dir, err) from err


@contextlib.contextmanager
def disk_errors(out_dir: pathlib.Path) -> Iterator[None]:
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


# --------------------------------------------------------------------------- whose files


def remove_staging(out_dir: pathlib.Path) -> None:
    """Remove staging directories left by a run killed while writing its outputs: those
    holding the runner's mark, and empty ones (killed before the mark); a folder of the
    user's that happens to share the prefix is left alone."""
    for stale in out_dir.glob(STAGING_PREFIX + "*"):
        if (stale / STAGING_MARK).is_file():
            shutil.rmtree(stale, ignore_errors=True)
        elif stale.is_dir():
            with contextlib.suppress(OSError):
                stale.rmdir()  # only if empty


def noted_outputs(out_dir: pathlib.Path) -> list[pathlib.Path]:
    """The outputs ``config.json`` lists that are still there: only regular files inside
    ``out_dir`` other than the run's own files, whatever the list (data too) says."""
    stored = _read_json_or_none(out_dir / CONFIG_FILE)
    names = stored.get("outputs") if isinstance(stored, dict) else None
    if not isinstance(names, list):
        return []
    root = out_dir.resolve()
    found = []
    for name in names:
        if not isinstance(name, str) or not name or name in RUN_FILES:
            continue
        relative = pathlib.PurePath(name)
        path = out_dir / relative
        if relative.is_absolute() or ".." in relative.parts or path.is_symlink():
            continue
        if path.is_file() and path.resolve().is_relative_to(root):
            found.append(path)
    return found


def note_outputs(out_dir: pathlib.Path, run_config: dict, written: Sequence[pathlib.Path]) -> None:
    """Add the files of ``written`` that lie in ``out_dir`` to ``config.json``'s outputs."""
    root = out_dir.resolve()
    names = set(run_config["outputs"])
    for path in written:
        full = pathlib.Path(path).resolve()
        if full.is_relative_to(root) and full != root:
            names.add(str(full.relative_to(root)))
    if names != set(run_config["outputs"]):
        run_config["outputs"] = sorted(names)
        write_json(out_dir / CONFIG_FILE, run_config)


def check_out_dir(out_dir: pathlib.Path, fresh: bool) -> None:
    """Refuse an ``out_dir`` the runner would overwrite files of the user's in: a
    ``config.json`` or ``summary.json`` that is not a run's, or, in a directory that is not
    a run, any file the runner did not write (unless ``fresh``: then the runner writes
    beside them and removes only its own files).

    Raises
    ------
    OutputDirError
        Naming the files that are not the runner's.
    """
    try:
        entries = sorted(out_dir.iterdir()) if out_dir.is_dir() else []
    except OSError as err:
        raise output_dir_error(out_dir, err) from err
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


# --------------------------------------------------------------------------- staged outputs


def write_outputs(
    write: Callable, what: str, args: tuple, out_dir: pathlib.Path
) -> list[pathlib.Path]:
    """Call ``write(*args, staging)`` (an experiment's ``plot``, ``artifacts`` or ``record``)
    with a fresh staging directory inside ``out_dir``, then move every file it wrote to the
    same place in ``out_dir`` with ``os.replace``: an output is replaced whole or not at all,
    and a ``write`` that fails or is killed half way leaves the previous outputs as they were.

    Returns the paths ``write`` returned, moved to ``out_dir``.

    Raises
    ------
    FileNotFoundError
        If ``write`` (named ``what`` in the message) returned a path that does not exist.
    """
    staging = pathlib.Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out_dir))
    try:
        mark = staging / STAGING_MARK
        mark.touch()  # so that a later run knows this directory is the runner's to remove
        written = _checked_paths(write(*args, staging), what)
        root = staging.resolve()
        resolved = [path.resolve() for path in written]
        for source in sorted(p for p in staging.rglob("*") if not p.is_dir() and p != mark):
            target = out_dir / source.relative_to(staging)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(source, target)
        return [
            out_dir / full.relative_to(root) if full.is_relative_to(root) else path
            for path, full in zip(written, resolved, strict=True)
        ]
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _checked_paths(returned: Any, what: str) -> list[pathlib.Path]:
    if returned is None:
        return []
    returned = [pathlib.Path(path) for path in returned]
    missing = [str(path) for path in returned if not path.exists()]
    if missing:
        raise FileNotFoundError(f"{what} returned paths that do not exist: {', '.join(missing)}")
    return returned
