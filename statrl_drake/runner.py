"""Run an experiment's trials: a process pool or Ray, streamed results, resume, progress.

:func:`run_experiment` runs the trials of an experiment module (the protocol it follows:
:mod:`statrl_drake.protocol`) into a run directory (its files: :mod:`statrl_drake.rundir`),
appending each trial's record to ``trials.jsonl`` the moment it finishes
(:mod:`statrl_drake.records`), then writes the summary, the figures and the artifacts.
Trial ``i``'s seed depends on the root seed and ``i`` only (:mod:`statrl_drake.seeds`), so a
run killed half way, or rerun with more trials, computes only the trials it lacks: kill a run
(even with SIGKILL), rerun it, and nothing is lost and nothing is computed twice.
:func:`run_trials` is the loop underneath, for any ``run_trial`` and list of seeds.

Every ``run_trial`` is called as ``run_trial(config, seed, progress=progress)``, with a
``progress(done, total)`` callable that is a no-op when nothing is shown; the reports of the
running trials appear beside the bar (``trial 3: 420/1000``), at most one per
:data:`PROGRESS_INTERVAL` seconds per trial (plus the first and the last).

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

Pool workers die with the main process, however it ends (:mod:`statrl_drake.lifetime`).
On Ctrl-C (or SIGTERM under ``statrl``, which turns it into the same ``KeyboardInterrupt``)
the main process terminates them (on Ray: cancels the trials' tasks) at once and the
interrupt propagates: finished trials are kept, the run resumes.

A trial that raises records nothing; the other trials still run and are kept, then
:class:`TrialError` names every failed trial's index and seed. Rerunning retries only those.
An error of ``summarize``, ``plot`` or ``artifacts`` on trials read back from
``trials.jsonl`` is :class:`~statrl_drake.records.TrialsFileError` (stored results are
data); on trials all computed in this run it propagates as it is.

The names of :mod:`statrl_drake.protocol`, :mod:`statrl_drake.records`,
:mod:`statrl_drake.rundir` and :mod:`statrl_drake.seeds` that users reach for are
importable from here too (``statrl_drake.runner.read_trials``, ``...config_hash``, ...).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import math
import os
import pathlib
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

from threadpoolctl import threadpool_limits
from tqdm import tqdm

from statrl_drake import rundir
from statrl_drake._files import dumps_json
from statrl_drake.backends import (
    BACKENDS,
    Backend,
    ProcessBackend,
    RemoteTraceback,
    SerialBackend,
    make_backend,
)
from statrl_drake.configs import MAX_TRIALS, ConfigError, apply_overrides, check_config
from statrl_drake.lifetime import die_with_parent
from statrl_drake.machine import machine_info
from statrl_drake.protocol import (
    ExperimentProtocolError,
    ResumeMismatchError,
    check_resume,
    complete_config_fields,
    config_hash,
    config_to_dict,
    equivalent_hash,
    experiment_name,
    fields_hash,
    load_experiment,
    make_config,
    to_json_value,
)
from statrl_drake.records import (
    TRIALS_FILE,
    TrialsFileError,
    append_record,
    read_trials,
    restamp_trials,
)
from statrl_drake.rundir import CONFIG_FILE, SUMMARY_FILE, OutputDirError, RunLockedError
from statrl_drake.rundir import STAGING_MARK as STAGING_MARK  # noqa: F401 - kept importable
from statrl_drake.rundir import STAGING_PREFIX as STAGING_PREFIX  # noqa: F401
from statrl_drake.seeds import check_int, trial_seeds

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

# Kept for code (and tests) written against the runner before it was split; not its API.
_fields_hash = fields_hash

PROGRESS_INTERVAL = 0.25
"""Seconds between two progress reports of one trial that reach the main process."""


# --------------------------------------------------------------------------- failures, results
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


# --------------------------------------------------------------------------- progress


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

    ``fn`` is called as ``fn(config, seed, progress=progress)`` (the protocol's one
    signature); ``send(index, done, total)`` is where the reports go (throttled by
    :class:`_Progress`; None: nowhere).

    BLAS is limited to one thread inside a trial, on every backend: trials run in parallel
    across processes, and the small matrices of most experiments run up to ten times slower
    when OpenBLAS spreads each product over threads (measured: 1000 x 40 Gram matrices).
    """
    progress = _Progress(index, send)
    _keep_freed_memory()
    start = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        result = fn(config, seed, progress=progress)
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
    """Run ``fn(config, seed, progress=...)`` for each seed, serially, in a process pool or
    on Ray.

    Parameters
    ----------
    fn : callable
        ``fn(config, seed, progress=None) -> dict``, e.g. an experiment's ``run_trial``
        (:mod:`statrl_drake.protocol`); it is always called with a ``progress(done, total)``
        callable, a no-op when nothing is shown. On the process and Ray backends it must be
        a module-level function of a module the workers can import.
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
    check_int("workers", workers, minimum=1)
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

    wants = progress or on_progress is not None
    task = functools.partial(_timed_trial, fn, config)
    with bar:
        executor.run(task, jobs, finish, report if wants else None)
    if failures:
        error = TrialError(failures)
        raise error from error.failures[0].exception
    return dict(sorted(results.items()))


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
    config = make_config(module, config, quick, n_trials, overrides)
    check_int("root_seed", root_seed, minimum=0)
    check_int("workers", workers, minimum=1)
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
    trials_path, summary_path, config_path = rundir.paths(out_dir)
    rundir.check_out_dir(out_dir, fresh)
    rundir.make_out_dir(out_dir)
    with rundir.exclusive_lock(out_dir):  # held until the last output is in place
        try:
            rundir.check_out_dir(out_dir, fresh)  # again, now that no other run can change it
            rundir.remove_staging(out_dir)
            outputs = rundir.noted_outputs(out_dir)
            if fresh:
                for path in (trials_path, summary_path, *outputs):
                    path.unlink(missing_ok=True)
                outputs = []
            stored = read_trials(trials_path, repair=True)
            equivalent = None
            if any(record["config_hash"] != digest for record in stored.values()):
                equivalent = equivalent_hash(config_path, name, digest, type(config))
            done = check_resume(
                stored, digest, seeds, config_path, fields, root_seed, equivalent, type(config)
            )
            if equivalent is not None and any(
                record["config_hash"] == equivalent for record in stored.values()
            ):
                restamp_trials(trials_path, equivalent, digest)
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
            rundir.write_json(config_path, run_config)
            handle = open(trials_path, "ab", buffering=0)  # noqa: SIM115 - closed by _run_missing
        except OSError as err:
            raise rundir.output_dir_error(out_dir, err) from err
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
            "machine": machine_info(),
        }
        resumed = len(todo) < len(seeds)
        with _stored_trial_errors(resumed, trials_path, name, "summarize"):
            summary = _summarize(module, config, trials, meta, start)
        args = (config, trials, summary)
        with rundir.disk_errors(out_dir):
            rundir.write_json(summary_path, summary)
            with _stored_trial_errors(resumed, trials_path, name, "plot"):
                figures = rundir.write_outputs(module.plot, "plot", args, out_dir)
            extra = getattr(module, "artifacts", None)
            artifacts = []
            if extra is not None:
                with _stored_trial_errors(resumed, trials_path, name, "artifacts"):
                    artifacts = rundir.write_outputs(extra, "artifacts", args, out_dir)
            rundir.note_outputs(out_dir, run_config, figures + artifacts)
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
                append_record(handle, line)
            except OSError as err:  # a full disk: stop the run, keep what is recorded
                raise OutputDirError(
                    f"cannot write to {trials_path}: {err.strerror or err}; trial {index} is "
                    "not recorded, the trials recorded before it are kept: free space and "
                    "rerun to resume"
                ) from err
            # Read back through JSON, so a fresh run hands summarize what a resumed one would.
            done[index] = json.loads(dumps_json(line))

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
