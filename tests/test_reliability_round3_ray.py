"""The Ray backend when its cluster cannot be reached, and SIGTERM on a run it started: one
line and exit 2 within a bounded time, and exit 143."""

from __future__ import annotations

import contextlib
import os
import pathlib
import signal
import socket
import subprocess
import sys
import textwrap
import time

import pytest
from _helpers import kill_group

from statrl_drake import backends, runner
from statrl_drake.cli import main

pytest.importorskip("ray")
TESTS_DIR = pathlib.Path(__file__).resolve().parent


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_an_address_that_refuses_is_one_line_exit_2_and_creates_nothing(toy, tmp_path, capsys):
    """Before: Ray retried for about two minutes (attempts printed every 40 s)."""
    out = tmp_path / "run"
    address = f"127.0.0.1:{_free_port()}"
    argv = ["run", "toy", "--quick", "--backend", "ray", "--address", address]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"statrl: error: cannot connect to Ray at {address}: Connection refused"]
    assert not out.exists()


@pytest.mark.slow  # Ray's own attempt to reach a head runs its timeout out (~20 s here)
def test_an_address_that_answers_tcp_but_is_not_ray_is_bounded(toy, tmp_path):
    with socket.socket() as silent:  # accepts connections (the kernel does), says nothing
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        address = f"127.0.0.1:{silent.getsockname()[1]}"
        executor = backends.RayBackend(address, connect_timeout=2)
        start = time.monotonic()
        with pytest.raises(backends.BackendError, match=f"cannot connect to Ray at {address}"):
            runner.run_experiment(toy, out_dir=tmp_path / "run", quick=True, backend=executor)
        assert time.monotonic() - start < 90  # a hang guard: without the bound, minutes
    assert not (tmp_path / "run").exists()


_CLI_RUN = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {tests_dir!r})
    from statrl_drake import experiments
    experiments.register("toy", "_toy_experiment")
    from statrl_drake.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)


def _start_toy_run(tmp_path, sleep: int, **popen) -> tuple[subprocess.Popen, pathlib.Path]:
    """``statrl run toy`` of 4 trials of ``sleep`` seconds on a local Ray cluster of its own,
    in a subprocess; returns once its trials file exists (the trials are running)."""
    script = tmp_path / "run_toy.py"
    script.write_text(_CLI_RUN.format(tests_dir=str(TESTS_DIR)))
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(TESTS_DIR), RAY_USAGE_STATS_ENABLED="0")
    env.pop("RAY_ADDRESS", None)
    argv = ["run", "toy", "--trials", "4", "--set", f"sleep={sleep}", "--backend", "ray"]
    process = subprocess.Popen(
        [sys.executable, str(script), *argv, "--out", str(out), "--no-progress"],
        env=env,
        **popen,
    )
    try:
        deadline = time.monotonic() + 180
        while not (out / runner.TRIALS_FILE).exists():
            assert process.poll() is None, f"the run exited with {process.returncode}"
            assert time.monotonic() < deadline, "the run did not start in 180 s"
            time.sleep(0.1)
    except BaseException:
        if popen.get("start_new_session"):
            os.killpg(process.pid, signal.SIGKILL)  # the run and its cluster
        else:
            process.kill()
        process.wait()
        raise
    return process, out


@pytest.mark.slow  # starts a local Ray cluster (~10-30 s)
def test_sigterm_on_a_run_with_its_own_local_cluster_exits_143(tmp_path):
    """Before: 130, as if Ctrl-C (ray.wait turns the handler's exception into a plain
    KeyboardInterrupt)."""
    process, _ = _start_toy_run(tmp_path, 3, stderr=subprocess.PIPE, start_new_session=True)
    try:
        time.sleep(2)  # trials running on the cluster
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=120)
    finally:
        kill_group(process)  # and what is left of its session (its cluster)
    assert process.returncode == 128 + signal.SIGTERM, stderr.decode()[-2000:]
    assert b"terminated (SIGTERM)" in stderr


def _descendants(root: int) -> dict[int, str]:
    """``pid -> command line`` of every descendant of ``root`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as handle:
                parent = int(handle.read().rsplit(b")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(parent, []).append(int(entry))
    found, stack = {}, [root]
    while stack:
        for child in children.get(stack.pop(), ()):
            with contextlib.suppress(OSError):
                with open(f"/proc/{child}/cmdline", "rb") as handle:
                    found[child] = handle.read().replace(b"\0", b" ").decode(errors="replace")
            stack.append(child)
    return found


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            return handle.read().rsplit(b")", 1)[1].split()[0] != b"Z"
    except OSError:
        return False


@pytest.mark.slow  # starts a local Ray cluster (~10-30 s)
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_sigkilled_driver_takes_its_local_cluster_with_it(tmp_path):
    """Before: Ray's dashboard and runtime-env agents outlived the driver by about a minute
    (they see their raylet die, then wait 60 s to report it to the dead head)."""
    process, _ = _start_toy_run(tmp_path, 5, stderr=subprocess.DEVNULL)
    left = {}
    try:
        time.sleep(2)  # the agents are up, trials running
        tree = _descendants(process.pid)
        assert any("Agent" in line for line in tree.values()), tree
        process.kill()
        process.wait()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            left = {pid: line for pid, line in tree.items() if _running(pid)}
            if not left:
                break
            time.sleep(0.2)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        for pid in left:  # only the processes this test's run started
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
    assert not left, left
