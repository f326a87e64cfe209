"""The Ray backend when its cluster cannot be reached, and SIGTERM on a run it started: one
line and exit 2 within a bounded time, and exit 143."""

from __future__ import annotations

import importlib
import os
import pathlib
import signal
import socket
import subprocess
import sys
import textwrap
import time

import pytest

from statrl_drake import backends, experiments, runner
from statrl_drake.cli import main

pytest.importorskip("ray")
TESTS_DIR = pathlib.Path(__file__).resolve().parent


@pytest.fixture
def toy(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.syspath_prepend(str(TESTS_DIR))
    monkeypatch.setattr(experiments, "_EXTRA", {})
    experiments.register("toy", "_toy_experiment")
    return importlib.import_module("_toy_experiment")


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


@pytest.mark.slow  # starts a local Ray cluster (~10-30 s)
def test_sigterm_on_a_run_with_its_own_local_cluster_exits_143(tmp_path):
    """Before: 130, as if Ctrl-C (ray.wait turns the handler's exception into a plain
    KeyboardInterrupt)."""
    script = tmp_path / "run_toy.py"
    script.write_text(_CLI_RUN.format(tests_dir=str(TESTS_DIR)))
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(TESTS_DIR), RAY_USAGE_STATS_ENABLED="0")
    env.pop("RAY_ADDRESS", None)
    argv = ["run", "toy", "--trials", "4", "--set", "sleep=3", "--backend", "ray"]
    process = subprocess.Popen(
        [sys.executable, str(script), *argv, "--out", str(out), "--no-progress"],
        stderr=subprocess.PIPE,
        env=env,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 180
        while not (out / runner.TRIALS_FILE).exists():
            assert process.poll() is None, f"the run exited with {process.returncode}"
            assert time.monotonic() < deadline, "the run did not start in 180 s"
            time.sleep(0.1)
        time.sleep(2)  # trials running on the cluster
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert process.returncode == 128 + signal.SIGTERM, stderr.decode()[-2000:]
    assert b"terminated (SIGTERM)" in stderr
