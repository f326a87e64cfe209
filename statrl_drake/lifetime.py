"""Worker processes die with the main process, however it ends.

Without this, the workers of a killed run live on, holding the caller's stdout and stderr
(``statrl run | tee`` never ends), and a local Ray cluster's processes outlive the run.

:func:`die_with_parent`
    Called first thing in a pool worker (the runner's process pool,
    :class:`statrl_drake.drake.pool.RolloutPool`): on Linux the kernel kills the worker when
    its parent exits (``PR_SET_PDEATHSIG``, so even after SIGKILL), elsewhere a thread in the
    worker watches the parent's pid.
:func:`start_reaper` / :func:`stop_reaper`
    Around a local Ray cluster the main process started. Ray ties its head processes to the
    main process, but the agents its raylet starts wait a minute for the dead head before
    they exit; on Linux a small watcher process (``python -m statrl_drake.lifetime --reap
    PID``, reading a pipe from the main process) notes the main process's descendants every
    half second and, when the pipe closes without the main process saying it shut the
    cluster down (a SIGKILL, a crash), kills those still running: the same pid and start
    time, never a process that reused a pid.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from typing import Any

__all__ = ["die_with_parent", "start_reaper", "stop_reaper"]

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


# --------------------------------------------------------------- pool workers
def die_with_parent(parent_pid: int) -> None:
    """Make this process (a pool worker) exit when its parent ``parent_pid`` does.

    On Linux the kernel kills it when the parent dies (``PR_SET_PDEATHSIG``), even by
    SIGKILL; elsewhere a thread polls the parent's pid. Call it first thing in a worker's
    initializer, with the parent's ``os.getpid()`` passed from the parent: a parent that
    died before the call is noticed too. Used by the trial pool and by
    :class:`statrl_drake.drake.pool.RolloutPool`.
    """
    if _set_parent_death_signal(signal.SIGKILL):
        if os.getppid() != parent_pid:  # the parent died before the call
            os._exit(1)
    else:
        watch_parent(parent_pid)


def _set_parent_death_signal(sig: int) -> bool:
    """Ask Linux to send ``sig`` to this process when its parent exits; False elsewhere."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes
        import ctypes.util

        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def watch_parent(parent_pid: int, interval: float = 0.5) -> None:
    """Exit this process (status 1) once its parent is no longer ``parent_pid``."""

    def watch() -> None:
        while True:
            time.sleep(interval)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="statrl-parent-watch", daemon=True).start()


# --------------------------------------------------------------- the local cluster's watcher
_REAP_INTERVAL = 0.5  # seconds between two notes of the main process's descendants
_REAP_DONE = b"shut down\n"


def start_reaper() -> Any:
    """Start the watcher of this process's descendants (Linux; ``None`` elsewhere or if it
    cannot be started: the cluster then still stops with Ray's own watchers)."""
    if not sys.platform.startswith("linux") or not os.path.isdir("/proc/self"):
        return None
    import subprocess

    try:
        return subprocess.Popen(
            [sys.executable, "-m", "statrl_drake.lifetime", "--reap", str(os.getpid())],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # Ctrl-C in a terminal is the main process's to handle
        )
    except OSError:
        return None


def stop_reaper(reaper: Any) -> None:
    """Tell the watcher the cluster was shut down, and let it go."""
    if reaper is None:
        return
    with contextlib.suppress(OSError, ValueError):
        reaper.stdin.write(_REAP_DONE)
        reaper.stdin.close()
    try:
        reaper.wait(timeout=5)
    except Exception:  # noqa: BLE001 - it exits on its own once the pipe is closed
        reaper.kill()


def _process_table() -> dict[int, tuple[int, int]]:
    """``pid -> (parent pid, start time in clock ticks)`` of every process in /proc."""
    table = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as handle:
                fields = handle.read().rsplit(b")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(fields) > 19:
            table[int(entry)] = (int(fields[1]), int(fields[19]))
    return table


def _descendants(table: dict[int, tuple[int, int]], root: int) -> dict[int, int]:
    """``pid -> start time`` of every descendant of ``root`` in ``table``."""
    children: dict[int, list[int]] = {}
    for pid, (parent, _) in table.items():
        children.setdefault(parent, []).append(pid)
    found, stack = {}, [root]
    while stack:
        for child in children.get(stack.pop(), ()):
            found[child] = table[child][1]
            stack.append(child)
    return found


def _reap(parent: int, pipe: Any) -> None:
    """The watcher: note ``parent``'s descendants until ``pipe`` ends; unless the parent
    wrote :data:`_REAP_DONE` first, SIGKILL the noted processes still running (the same
    pid and start time: never a process that reused a pid)."""
    import select

    seen: dict[int, int] = {}
    received = b""
    while True:
        table = _process_table()
        if parent in table:
            seen.update(_descendants(table, parent))
        ready, _, _ = select.select([pipe], [], [], _REAP_INTERVAL)
        if ready:
            chunk = os.read(pipe.fileno(), 64)
            received += chunk
            if not chunk:
                break
    if received == _REAP_DONE:
        return
    seen.pop(os.getpid(), None)
    table = _process_table()
    for pid, started in seen.items():
        if pid in table and table[pid][1] == started:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


if __name__ == "__main__" and len(sys.argv) == 3 and sys.argv[1] == "--reap":
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _reap(int(sys.argv[2]), sys.stdin.buffer)
