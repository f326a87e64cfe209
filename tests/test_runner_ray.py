"""The runner's backends side by side: the same trials on the serial, process-pool and Ray
backends, and streaming, resume, failures and progress on a local Ray cluster.

One local cluster (2 CPUs, bound to 127.0.0.1, a small object store) serves the module; it
takes a few seconds to start, and each new job (driver) on it a second or two more for its
workers.
"""

from __future__ import annotations

import importlib
import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from _helpers import file_lines, kill_group, run_quietly

from statrl_drake import backends, cli, experiments, runner

TESTS_DIR = pathlib.Path(__file__).resolve().parent
TIMING = {"seconds"}
META_TIMING = {"elapsed_seconds", "trial_seconds"}


@pytest.fixture(scope="module")
def cluster():
    """A local Ray cluster with 2 CPUs on 127.0.0.1; its workers can import tests/."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # bind 127.0.0.1 only
        patch.setenv("RAY_USAGE_STATS_ENABLED", "0")
        path = os.environ.get("PYTHONPATH")
        patch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(TESTS_DIR), path])))
        patch.delenv("RAY_ADDRESS", raising=False)
        ray = pytest.importorskip("ray")
        context = ray.init(
            num_cpus=2,
            include_dashboard=False,
            _node_ip_address="127.0.0.1",
            object_store_memory=80 * 2**20,
            log_to_driver=False,
        )
        try:  # the environment stays, for the drivers the tests start
            yield context.address_info["gcs_address"]
        finally:
            ray.shutdown()


@pytest.fixture
def toy(monkeypatch: pytest.MonkeyPatch):
    """The remote toy, importable here and by the workers, registered as ``toy_remote``."""
    monkeypatch.syspath_prepend(str(TESTS_DIR))
    monkeypatch.setattr(experiments, "_EXTRA", {})
    experiments.register("toy_remote", "_toy_remote_experiment")
    return importlib.import_module("_toy_remote_experiment")


def _records(path: pathlib.Path) -> list[dict]:
    """The lines of ``trials.jsonl`` without their timing, in the file's order."""
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    return [{k: v for k, v in line.items() if k not in TIMING} for line in lines]


def _untimed(summary: dict) -> dict:
    meta = {k: v for k, v in summary["meta"].items() if k not in META_TIMING}
    return dict(summary, meta=meta)


# --------------------------------------------------------------------------- identity


@pytest.mark.parametrize(
    "name, n_trials",
    [
        ("toy_remote", 4),
        pytest.param(  # a trial that reports progress; ~8 s
            "statrl_drake.experiments.fig5_5", 2, marks=pytest.mark.slow
        ),
        ("statrl_drake.experiments.fig4_7", 2),  # Drake in the workers
    ],
)
def test_same_trials_and_summary_on_every_backend(cluster, toy, tmp_path, name, n_trials):
    """Byte-identical trials.jsonl lines (``seconds`` aside, sorted by index: the parallel
    backends write in completion order) and summaries (timing aside)."""
    runs = {
        "serial": dict(backend="serial"),
        "process": dict(backend="process", workers=2),
        "ray": dict(backend="ray"),
    }
    records, summaries = {}, {}
    for backend, options in runs.items():
        result = run_quietly(name, tmp_path / backend, quick=True, n_trials=n_trials, **options)
        records[backend] = sorted(_records(result.trials_path), key=lambda r: r["index"])
        summaries[backend] = _untimed(json.loads(result.summary_path.read_text()))
    assert [r["index"] for r in records["serial"]] == list(range(n_trials))
    assert records["process"] == records["serial"]
    assert records["ray"] == records["serial"]
    assert summaries["process"] == summaries["serial"]
    assert summaries["ray"] == summaries["serial"]
    if name == "toy_remote":  # one BLAS thread inside every trial, on every backend
        assert {r["result"]["blas_threads"] for rs in records.values() for r in rs} == {1}


# --------------------------------------------------------------------------- failures


def test_a_failed_trial_is_named_and_the_others_are_kept_on_ray(cluster, toy, tmp_path):
    seeds = runner.trial_seeds(0, 4)
    fail_file = tmp_path / "fail.txt"
    fail_file.write_text(f"{seeds[2]}\n")
    config = toy.Config(n_trials=4, side_log=str(tmp_path / "side.log"), fail_file=str(fail_file))
    with pytest.raises(runner.TrialError, match=rf"trial 2 \(seed {seeds[2]}\)") as caught:
        run_quietly(toy, tmp_path / "run", config, backend="ray")
    assert [failure.index for failure in caught.value.failures] == [2]
    failure = caught.value.failures[0]
    assert failure.error == f"RuntimeError: toy failure for seed {seeds[2]}"
    assert "_toy_remote_experiment.py" in failure.traceback  # the worker's traceback
    assert sorted(r["index"] for r in _records(tmp_path / "run" / "trials.jsonl")) == [0, 1, 3]

    fail_file.unlink()  # rerun: only the failed trial is computed
    result = run_quietly(toy, tmp_path / "run", config, backend="ray")
    assert file_lines(tmp_path / "side.log")[3:] == [str(seeds[2])]
    assert result.trials == run_quietly(toy, tmp_path / "serial", config).trials


def test_a_non_finite_result_fails_its_trial_on_ray(cluster, toy, tmp_path):
    seed = runner.trial_seeds(0, 3)[1]
    config = toy.Config(n_trials=3, nan_seeds=(seed,))
    with pytest.raises(runner.TrialError, match=r"trial 1 .*result\['mean'\] is nan"):
        run_quietly(toy, tmp_path, config, backend="ray")
    assert sorted(r["index"] for r in _records(tmp_path / "trials.jsonl")) == [0, 2]


# --------------------------------------------------------------------------- progress


def test_progress_reports_arrive_from_ray_workers_before_the_result(cluster, toy):
    events: list[tuple] = []
    config = toy.Config(n_steps=4)
    results = runner.run_trials(
        toy.run_trial,
        config,
        runner.trial_seeds(0, 3),
        backend="ray",
        progress=False,
        on_progress=lambda index, done, total: events.append(("progress", index, done, total)),
        on_result=lambda index, seed, result, seconds: events.append(("result", index)),
    )
    assert sorted(results) == [0, 1, 2]
    for index in range(3):
        mine = [event for event in events if event[1] == index]
        assert mine[0][:2] == ("progress", index) and mine[0][3] == 4
        assert mine[-2] == ("progress", index, 4, 4)  # the last report, then the result
        assert mine[-1] == ("result", index)


# --------------------------------------------------------------------------- kill, resume

_KILLED_RUN = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {tests_dir!r})
    import _toy_remote_experiment as toy
    from statrl_drake.runner import run_experiment
    config = toy.Config(n_trials=8, sleep=0.3, side_log={side_log!r})
    run_experiment(toy, config, out_dir={out_dir!r}, backend="ray", address={address!r},
                   progress=False)
    """
)


def _wait_for_idle_cluster(timeout: float) -> None:
    import ray

    deadline = time.monotonic() + timeout
    while ray.available_resources().get("CPU", 0) < ray.cluster_resources()["CPU"]:
        assert time.monotonic() < deadline, "the killed run's tasks still hold the cluster"
        time.sleep(0.05)


def test_a_run_killed_on_ray_resumes_losing_and_repeating_nothing(cluster, toy, tmp_path):
    side_log, out_dir = tmp_path / "side.log", tmp_path / "run"
    script = _KILLED_RUN.format(
        tests_dir=str(TESTS_DIR), side_log=str(side_log), out_dir=str(out_dir), address=cluster
    )
    process = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    trials_path = out_dir / "trials.jsonl"
    try:
        deadline = time.monotonic() + 90
        while len(file_lines(trials_path)) < 3:
            assert process.poll() is None, f"the run exited with {process.returncode}"
            assert time.monotonic() < deadline, "the run wrote fewer than 3 trials in 90 s"
            time.sleep(0.02)
    finally:
        kill_group(process)
    kept = runner.read_trials(trials_path)
    assert 3 <= len(kept) < 8
    _wait_for_idle_cluster(timeout=30)  # the dead driver's tasks are gone

    config = toy.Config(n_trials=8, sleep=0.3, side_log=str(side_log))
    before = len(file_lines(side_log))  # trials computed by the killed run, kept or not
    resumed = run_quietly(toy, out_dir, config, backend="ray")
    recomputed = [int(seed) for seed in file_lines(side_log)[before:]]
    seeds = runner.trial_seeds(0, 8)
    assert sorted(recomputed) == sorted(seeds[i] for i in range(8) if i not in kept)
    assert sorted(runner.read_trials(trials_path)) == list(range(8))
    assert resumed.trials == run_quietly(toy, tmp_path / "serial", config).trials


# --------------------------------------------------------------------------- CLI, errors


def test_cli_runs_on_ray(cluster, toy, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["run", "toy_remote", "--backend", "ray", "--out", str(out)]
    assert cli.main([*argv, "--quick", "--no-progress"]) == 0
    assert sorted(runner.read_trials(out / "trials.jsonl")) == [0, 1]
    assert "2 trials in" in capsys.readouterr().out


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--backend", "ray", "--workers", "2"], "--workers sets the process pool's size"),
        (["--address", "auto"], "--address is for the ray backend, not 'serial'"),
        (["--backend", "serial", "--workers", "2"], "the serial backend runs one trial"),
        (["--backend", "gpu"], "invalid choice: 'gpu'"),
    ],
)
def test_cli_rejects_bad_backend_arguments(toy, tmp_path, capsys, extra, message):
    out = tmp_path / "run"
    assert cli.main(["run", "toy_remote", "--out", str(out), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_ray_missing_is_one_line_before_anything_is_written(toy, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    out = tmp_path / "run"
    argv = ["run", "toy_remote", "--backend", "ray", "--out", str(out)]
    assert cli.main(argv) == 2
    assert "the ray backend needs Ray: pip install 'statrl_drake[ray]'" in capsys.readouterr().err
    assert not out.exists()
    with pytest.raises(backends.BackendError, match="needs Ray"):
        runner.run_trials(toy.run_trial, toy.Config(), [1], backend="ray", progress=False)


_CLI_RUN = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {tests_dir!r})
    from statrl_drake import cli, experiments
    experiments.register("toy_remote", "_toy_remote_experiment")
    sys.exit(cli.main(["run", "toy_remote", "--backend", "ray", "--address", {address!r},
                       "--trials", "8", "--set", "sleep=0.3", "--out", {out_dir!r},
                       "--no-progress"]))
    """
)


@pytest.mark.slow  # ~10 s: a second driver and its workers
def test_sigterm_stops_a_cli_run_on_ray_like_ctrl_c(cluster, tmp_path):
    """ray.init makes SIGTERM a plain exit; statrl keeps its own handler (exit 143)."""
    out_dir = tmp_path / "run"
    script = _CLI_RUN.format(tests_dir=str(TESTS_DIR), address=cluster, out_dir=str(out_dir))
    process = subprocess.Popen(
        [sys.executable, "-c", script], start_new_session=True, stderr=subprocess.PIPE
    )
    try:
        deadline = time.monotonic() + 90
        while len(file_lines(out_dir / "trials.jsonl")) < 2:
            assert process.poll() is None, f"the run exited with {process.returncode}"
            assert time.monotonic() < deadline, "the run wrote fewer than 2 trials in 90 s"
            time.sleep(0.02)
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=60)
    finally:
        kill_group(process)  # and what is left of its session
    assert process.returncode == 128 + signal.SIGTERM, stderr.decode()[-2000:]
    assert b"terminated (SIGTERM)" in stderr and b"rerun to resume" in stderr
    assert 2 <= len(runner.read_trials(out_dir / "trials.jsonl")) < 8
    _wait_for_idle_cluster(timeout=30)


@pytest.mark.slow  # Ray retries a task whose worker died (3 times), each on a new worker
def test_a_trial_that_kills_its_worker_fails_alone_on_ray(cluster, toy, tmp_path):
    seeds = runner.trial_seeds(0, 3)
    config = toy.Config(n_trials=3, crash_seeds=(seeds[1],))
    with pytest.raises(runner.TrialError, match=rf"trial 1 \(seed {seeds[1]}\)") as caught:
        run_quietly(toy, tmp_path, config, backend="ray")
    assert [failure.index for failure in caught.value.failures] == [1]
    assert caught.value.failures[0].error.startswith("WorkerCrashedError: The worker died")
    assert sorted(r["index"] for r in _records(tmp_path / "trials.jsonl")) == [0, 2]
