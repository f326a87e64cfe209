"""Where trials run: in this process, in a local process pool, or as tasks on a Ray cluster.

A backend is a small executor: :meth:`Backend.run` is handed a picklable ``task`` (one trial:
``task(seed, index, send) -> (result, seconds)``, see :func:`statrl_drake.runner.run_trials`),
the ``(index, seed)`` jobs, and two callbacks that it calls in the calling thread:
``finish(index, seed, outcome)`` as each trial ends (``outcome`` is the ``(result, seconds)``
pair or the exception the trial raised), and ``report(index, done, total)`` with the progress
reports the trials send (``None`` when nobody listens; the task then gets ``send=None``).
Streaming into ``trials.jsonl``, resuming, the progress bar and the handling of failed trials
are the runner's, the same for every backend; a backend only moves trials, their progress
reports and their outcomes between processes. A backend guarantees that a trial's progress
reports reach ``report`` before its outcome reaches ``finish``, and that ``finish`` is called
exactly once per job, whatever happens to the others.

``SerialBackend``
    Every trial in this process, one after the other.
``ProcessBackend(workers)``
    A :class:`concurrent.futures.ProcessPoolExecutor` with the ``"spawn"`` start method (Drake
    and ``fork`` do not mix). Workers die with the main process, however it ends
    (:func:`statrl_drake.lifetime.die_with_parent`) and ignore SIGINT: on
    Ctrl-C the main process terminates them at once. Progress reports travel over a
    ``SimpleQueue``. A worker that dies (a crash in native code, the out-of-memory killer)
    breaks the pool: the trials it left unfinished are rerun in a fresh pool, and a trial that
    was running then is rerun alone in a fresh worker first; if that worker dies too, that
    trial alone is reported as failed (:class:`WorkerCrashedError`).
``RayBackend(address=None)``
    Each trial a Ray task asking for one CPU, on the cluster at ``address`` (``"HOST:PORT"``
    of its head node, ``"auto"`` for the one started with ``ray start`` on this machine,
    ``"ray://HOST:10001"`` through Ray Client). A ``HOST:PORT`` address is tried with a plain
    TCP connection first (``connect_timeout`` seconds, 10 by default), and Ray's own attempts
    to reach the head are bounded by the same timeout, so an unreachable cluster is one
    :class:`BackendError` within seconds instead of minutes of retries. Without an address:
    the cluster in the environment variable ``RAY_ADDRESS`` if it is set, else a new local
    cluster started for the run and shut down after it. That local cluster uses every core of
    this machine and listens on 127.0.0.1 only, unless the environment already says otherwise
    (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER``) or Ray was imported earlier. It dies with the main
    process however that ends (a watcher process kills what is left of it after a SIGKILL
    or a crash: :func:`statrl_drake.lifetime.start_reaper`). If this process is
    already connected to Ray (``ray.init`` was called), that connection is used as it is and
    left open. ``ray.init`` turns SIGTERM into a plain exit; the handler the caller had is put
    back (``statrl`` turns SIGTERM into a clean stop). Progress reports go to a small actor (no
    CPU of its own) that the main process drains; a trial waits for its last report to be
    delivered before it returns. A trial that raises is reported with the worker's traceback; a
    worker or node that dies is retried by Ray (its default ``max_retries``, trials being pure
    functions of their seed), then reported as failed. On Ctrl-C the main process cancels the
    trials still queued or running. The workers need this package installed in the same version
    (the robot models and scenarios ship inside it) and whatever the experiment's module
    imports; the trial function and config are pickled, by reference to their modules.

Every backend runs the same ``task`` (the runner's trial wrapper), which limits BLAS to one
thread inside the trial wherever it runs: trials run side by side, and results computed with
one BLAS thread or several can differ in the last bits, so the limit is also what makes one
seed give byte-identical results on all three backends.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import math
import multiprocessing
import os
import signal
import socket
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from statrl_drake.lifetime import die_with_parent, start_reaper, stop_reaper

__all__ = [
    "BACKENDS",
    "Backend",
    "BackendError",
    "ProcessBackend",
    "RayBackend",
    "RemoteTraceback",
    "SerialBackend",
    "WorkerCrashedError",
    "die_with_parent",
    "make_backend",
]

BACKENDS = ("serial", "process", "ray")
"""The names :func:`make_backend` takes."""

Job = tuple[int, int]  # (trial index, seed)
Finish = Callable[[int, int, Any], None]
Report = Callable[[int, int, int], None]


class BackendError(RuntimeError):
    """A backend cannot run trials: Ray is not installed, or its cluster cannot be reached."""


class RemoteTraceback(Exception):
    """The formatted traceback of a trial that raised in another process or on another node,
    chained as the ``__cause__`` of the exception :meth:`Backend.run` hands to ``finish``."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def __str__(self) -> str:
        return self.text


class Backend:
    """Runs trials somewhere (see the module docstring); subclasses override :meth:`run`."""

    name = "backend"

    def run(
        self, task: Callable, jobs: Sequence[Job], finish: Finish, report: Report | None
    ) -> None:
        """Run ``task(seed, index, send)`` for every ``(index, seed)`` of ``jobs``; call
        ``finish(index, seed, outcome)`` once per job as it ends and ``report(index, done,
        total)`` with the reports the trials send, both in the calling thread."""
        raise NotImplementedError

    @contextlib.contextmanager
    def session(self) -> Iterator[Backend]:
        """Hold whatever the backend needs across several :meth:`run` calls (a Ray
        connection); the runner enters it before the output directory is touched, so an
        unreachable cluster is reported before anything is written."""
        yield self


class SerialBackend(Backend):
    """Every trial in this process, in job order."""

    name = "serial"

    def run(
        self, task: Callable, jobs: Sequence[Job], finish: Finish, report: Report | None
    ) -> None:
        for index, seed in jobs:
            try:
                outcome: Any = task(seed, index, report)
            except Exception as error:  # noqa: BLE001 - handed to finish
                outcome = error
            finish(index, seed, outcome)


# --------------------------------------------------------------------------- process pool

_PROGRESS_QUEUE: Any = None  # in a pool worker: where its trials' reports go


def _send_to_parent(index: int, done: int, total: int) -> None:
    # SimpleQueue.put writes the message to the pipe before returning (a message this small
    # is one atomic write), so it arrives before the trial's result does.
    _PROGRESS_QUEUE.put((index, done, total))


def _pool_worker_init(parent_pid: int, progress_queue: Any) -> None:
    """Set up a pool worker: it dies with the main process and leaves Ctrl-C to it.

    Without this, workers of a killed run live on, holding the caller's stdout and stderr
    (``statrl run | tee`` never ends). SIGINT is ignored: the main process turns Ctrl-C (and
    SIGTERM) into stopping the workers itself, so no worker reports a trial as failed by
    KeyboardInterrupt.
    """
    global _PROGRESS_QUEUE
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _PROGRESS_QUEUE = progress_queue
    die_with_parent(parent_pid)


def _stop_workers(executor: concurrent.futures.ProcessPoolExecutor) -> None:
    """Terminate the pool's processes now, rather than wait for their trials to finish."""
    processes = getattr(executor, "_processes", None) or {}
    for process in list(processes.values()):
        with contextlib.suppress(Exception):
            process.terminate()
    executor.shutdown(wait=False, cancel_futures=True)


class ProcessBackend(Backend):
    """A spawn process pool of ``workers`` processes (fewer if there are fewer jobs)."""

    name = "process"

    def __init__(self, workers: int = 2) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be an int >= 1, got {workers!r}")
        self.workers = workers

    def run(
        self, task: Callable, jobs: Sequence[Job], finish: Finish, report: Report | None
    ) -> None:
        if not jobs:
            return
        context = multiprocessing.get_context("spawn")
        queue = context.SimpleQueue() if report is not None else None
        breaks: dict[Job, int] = {}
        pending = list(jobs)
        try:
            while pending:
                unstarted, suspects, _ = self._pool(
                    context, queue, task, pending, finish, report, self.workers
                )
                for job in unstarted + suspects:
                    breaks[job] = breaks.get(job, 0) + 1
                # A trial seen running when its worker died, or caught in two broken pools, is
                # run alone in a fresh worker: if that one dies too, the trial killed it.
                alone = suspects + [job for job in unstarted if breaks[job] >= 2]
                for job in alone:
                    again, died, code = self._pool(context, queue, task, [job], finish, report, 1)
                    if again or died:
                        finish(job[0], job[1], WorkerCrashedError(job[0], code))
                pending = [job for job in unstarted if job not in alone]
        finally:
            if queue is not None:
                queue.close()

    @staticmethod
    def _pool(context, queue, task, jobs, finish, report, workers):
        """Run ``jobs`` in one pool. If a worker dies, the pool breaks: return the jobs it
        left unfinished as ``(not seen running, seen running, a dead worker's exit code)``;
        else ``([], [], None)``."""

        def drain() -> None:
            while queue is not None and not queue.empty():
                report(*queue.get())

        executor = concurrent.futures.ProcessPoolExecutor(
            max_workers=max(1, min(workers, len(jobs))),
            mp_context=context,
            initializer=_pool_worker_init,
            initargs=(os.getpid(), queue),
        )
        send = _send_to_parent if queue is not None else None
        broken: list[concurrent.futures.Future] = []
        started: set[concurrent.futures.Future] = set()
        processes: dict = {}  # kept here: the pool forgets its processes when it breaks
        try:
            futures = {
                executor.submit(task, seed, index, send): (index, seed) for index, seed in jobs
            }
            processes.update(getattr(executor, "_processes", None) or {})
            pending = set(futures)
            while pending:
                done, pending = concurrent.futures.wait(
                    pending, timeout=0.1, return_when=concurrent.futures.FIRST_COMPLETED
                )
                started.update(f for f in pending if f.running())
                processes.update(getattr(executor, "_processes", None) or {})
                drain()
                for future in done:
                    index, seed = futures[future]
                    error = future.exception()
                    if isinstance(error, concurrent.futures.process.BrokenProcessPool):
                        broken.append(future)
                        continue
                    finish(index, seed, error if error is not None else future.result())
        except BaseException:
            _stop_workers(executor)  # Ctrl-C, SIGTERM (see cli) or an error in a callback
            raise
        executor.shutdown(wait=True)
        drain()
        code = None
        if broken:  # read after the shutdown: a dead worker's exit code is set once reaped
            codes = [process.exitcode for process in processes.values()]
            code = next((c for c in codes if c not in (None, 0)), None)
        return (
            [futures[f] for f in broken if f not in started],
            [futures[f] for f in broken if f in started],
            code,
        )


class WorkerCrashedError(RuntimeError):
    """A trial ended its worker process (a crash in native code, the out-of-memory killer,
    ``os._exit``): it was run alone in a fresh worker and that worker died too."""

    def __init__(self, index: int, exitcode: int | None) -> None:
        how = "" if exitcode is None else (
            f" (killed by signal {-exitcode})" if exitcode < 0 else f" (exit code {exitcode})"
        )  # fmt: skip
        super().__init__(
            f"the worker process died while running trial {index}{how}, also when it ran "
            "alone in a fresh worker; the pool's other trials were rerun"
        )


# --------------------------------------------------------------------------- Ray

RAY_MISSING = (
    "the ray backend needs Ray: pip install 'statrl_drake[ray]' (or pip install ray), here and "
    "on every node of the cluster"
)
_LOCAL_ONLY = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"  # "0": a local Ray binds 127.0.0.1 only


def _import_ray(local: bool) -> Any:
    if local and "ray" not in sys.modules:
        os.environ.setdefault(_LOCAL_ONLY, "0")  # read by Ray when it is imported
    try:
        import ray
    except ImportError as err:
        raise BackendError(RAY_MISSING) from err
    return ray


class _ProgressSink:
    """A Ray actor collecting the trials' progress reports until the main process drains
    them."""

    def __init__(self) -> None:
        self.reports: list[tuple[int, int, int]] = []

    def report(self, index: int, done: int, total: int) -> None:
        self.reports.append((index, done, total))

    def drain(self) -> list[tuple[int, int, int]]:
        reports, self.reports = self.reports, []
        return reports


def _ray_trial(task: Callable, seed: int, index: int, sink: Any) -> tuple[dict, float]:
    """One trial in a Ray worker; its reports go to ``sink`` (an actor), the last one
    delivered before the result is returned, so the main process sees it first."""
    if sink is None:
        return task(seed, index, None)
    import ray

    last: list[Any] = []

    def send(index: int, done: int, total: int) -> None:
        last[:] = [sink.report.remote(index, done, total)]

    try:
        return task(seed, index, send)
    finally:
        if last:  # actor calls from one caller run in order: all reports are in
            ray.get(last[0])


class RayBackend(Backend):
    """Each trial a one-CPU Ray task on the cluster at ``address`` (None: a local cluster
    started for the run, bound to 127.0.0.1); see the module docstring.

    Parameters
    ----------
    address : str, optional
        What ``ray.init(address=...)`` takes: ``"auto"``, ``"HOST:PORT"`` of a running
        cluster's head, or ``"ray://HOST:10001"`` (Ray Client). None: ``RAY_ADDRESS`` if
        set, else a new local cluster. Ignored if this process is already connected to Ray.
    init_options : dict, optional
        More keyword arguments for ``ray.init`` (e.g. ``{"num_cpus": 2}`` for the local
        cluster, or a ``runtime_env``).
    connect_timeout : float
        Seconds to wait for a cluster at ``address`` to answer (a TCP connection to
        ``HOST:PORT``, then each of Ray's attempts to reach its head) before
        :class:`BackendError`.
    """

    name = "ray"

    def __init__(
        self,
        address: str | None = None,
        init_options: dict | None = None,
        connect_timeout: float = 10.0,
    ) -> None:
        if address is not None and (not isinstance(address, str) or not address.strip()):
            raise ValueError(f"address must be a non-empty str or None, got {address!r}")
        if (
            isinstance(connect_timeout, bool)
            or not isinstance(connect_timeout, (int, float))
            or not 0 < connect_timeout < math.inf
        ):
            raise ValueError(f"connect_timeout must be a positive number, got {connect_timeout!r}")
        self.address = address
        self.init_options = dict(init_options or {})
        self.connect_timeout = float(connect_timeout)
        self._depth = 0
        self._owned = False
        self._reaper: Any = None

    @contextlib.contextmanager
    def session(self) -> Iterator[RayBackend]:
        """Connect to Ray (start the local cluster) unless connected; the outermost session
        disconnects (and stops the local cluster) on exit if it connected."""
        address = self.address or os.environ.get("RAY_ADDRESS") or "local"
        ray = _import_ray(local=address == "local")
        if self._depth == 0 and not ray.is_initialized():
            options = {"include_dashboard": False, **self.init_options}
            if address == "local":
                options.setdefault("_node_ip_address", "127.0.0.1")
            main = threading.current_thread() is threading.main_thread()
            sigterm = signal.getsignal(signal.SIGTERM) if main else None
            where = "a new local cluster" if address == "local" else address
            if address != "local":
                _probe(address, self.connect_timeout)
            try:
                with _bounded_connect(address != "local", self.connect_timeout):
                    ray.init(address=address, **options)
            except (ConnectionError, ValueError, RuntimeError) as err:
                raise BackendError(f"cannot connect to Ray at {where}: {_first_line(err)}") from err
            finally:
                if main and sigterm is not None:  # ray.init makes SIGTERM a sys.exit
                    signal.signal(signal.SIGTERM, sigterm)
            self._owned = True
            self._reaper = start_reaper() if address == "local" else None
        self._depth += 1
        try:
            yield self
        finally:
            self._depth -= 1
            if self._depth == 0 and self._owned:
                self._owned = False
                try:
                    ray.shutdown()
                finally:
                    stop_reaper(self._reaper)
                    self._reaper = None

    def run(
        self, task: Callable, jobs: Sequence[Job], finish: Finish, report: Report | None
    ) -> None:
        if not jobs:
            return
        with self.session():
            self._run(task, list(jobs), finish, report)

    def _run(self, task: Callable, jobs: list[Job], finish: Finish, report: Report | None) -> None:
        import ray

        sink = None
        if report is not None:
            sink = ray.remote(num_cpus=0)(_ProgressSink).remote()
        remote = ray.remote(num_cpus=1)(_ray_trial)
        task_ref = ray.put(task)
        refs = {remote.remote(task_ref, seed, index, sink): (index, seed) for index, seed in jobs}
        pending = list(refs)

        def drain() -> None:
            if sink is not None:
                for item in ray.get(sink.drain.remote()):
                    report(*item)

        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1, timeout=0.1)
                if ready and pending:  # collect whatever else has finished meanwhile
                    more, pending = ray.wait(pending, num_returns=len(pending), timeout=0)
                    ready += more
                drain()
                for ref in ready:
                    index, seed = refs[ref]
                    finish(index, seed, _ray_outcome(ray, ref))
        except BaseException:
            for ref in pending:  # Ctrl-C, SIGTERM (see cli) or an error in a callback
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
            raise
        finally:
            if sink is not None:
                with contextlib.suppress(Exception):
                    ray.kill(sink)


def _probe(address: str, timeout: float) -> None:
    """:class:`BackendError` unless ``HOST:PORT`` (or ``ray://HOST:PORT``) accepts a TCP
    connection within ``timeout`` seconds; other forms (``"auto"``) are left to Ray."""
    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit() or not host:
        return
    host = host.strip("[]")  # [::1]:6379
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except TimeoutError:
        raise BackendError(
            f"cannot connect to Ray at {address}: no answer within {timeout:g} s"
        ) from None
    except OSError as err:
        raise BackendError(f"cannot connect to Ray at {address}: {err.strerror or err}") from None


_CONNECT_SETTINGS = ("RAY_py_gcs_connect_timeout_s", "RAY_gcs_server_port_wait_time_s")
"""Ray's settings for how long a driver tries to reach a cluster's head (each attempt's
timeout, the number of attempts); by default about two minutes for an address that answers
TCP but is not a Ray head."""


@contextlib.contextmanager
def _bounded_connect(remote: bool, timeout: float) -> Iterator[None]:
    """Bound Ray's attempts to reach a remote head to one of ``timeout`` seconds, unless the
    environment already sets them; the environment is restored afterwards."""
    if not remote:
        yield
        return
    values = {_CONNECT_SETTINGS[0]: str(max(1, math.ceil(timeout))), _CONNECT_SETTINGS[1]: "1"}
    added = [key for key in values if key not in os.environ]
    os.environ.update({key: values[key] for key in added})
    try:
        yield
    finally:
        for key in added:
            os.environ.pop(key, None)


def _first_line(error: BaseException) -> str:
    """An exception's message on one line (Ray's connection errors span several)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return lines[0] if lines else type(error).__name__


def _ray_outcome(ray: Any, ref: Any) -> Any:
    """A finished task's ``(result, seconds)``, or the exception it raised, with the
    worker's traceback chained as a :class:`RemoteTraceback`."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as err:
        cause = err.cause if isinstance(err.cause, BaseException) else err
        error = cause if isinstance(cause, Exception) else RuntimeError(str(cause))
        error.__cause__ = RemoteTraceback(str(err))
        return error
    except ray.exceptions.RayError as err:  # a worker or node died, an object was lost
        return err


def make_backend(
    backend: str | Backend | None = None, workers: int = 1, address: str | None = None
) -> Backend:
    """The backend for a run.

    Parameters
    ----------
    backend : {"serial", "process", "ray"}, Backend or None
        None picks ``"serial"`` for ``workers == 1`` and ``"process"`` otherwise.
    workers : int
        The process pool's size. The Ray backend takes none: the cluster's CPUs decide how
        many trials run at once (start a local one with ``ray start --head --num-cpus W`` and
        pass ``address="auto"`` to limit it).
    address : str, optional
        The Ray cluster (:class:`RayBackend`); only with ``backend="ray"``.

    Raises
    ------
    ValueError
        For an unknown name, an address without the Ray backend, or workers with it.
    """
    if isinstance(backend, Backend):
        if address is not None:
            raise ValueError("address is for backend='ray'; give it to the RayBackend instead")
        return backend
    if backend is None:
        backend = "serial" if workers == 1 else "process"
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if address is not None and backend != "ray":
        raise ValueError(f"address is for the ray backend, not {backend!r}")
    if backend == "ray":
        if workers != 1:
            raise ValueError(
                "workers sets the process pool's size; with the ray backend the cluster's "
                "CPUs decide how many trials run at once"
            )
        return RayBackend(address)
    if backend == "process":
        return ProcessBackend(workers)
    if workers != 1:
        raise ValueError(f"the serial backend runs one trial at a time, got workers={workers}")
    return SerialBackend()
