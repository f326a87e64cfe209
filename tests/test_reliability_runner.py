"""The runner and `statrl run` under kills, damaged files and bad input, and trial progress.

Processes are started in their own session and killed by session in a ``finally``, so that a
failing test leaves nothing running.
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

from statrl_drake import experiments, runner
from statrl_drake.cli import main

TESTS_DIR = pathlib.Path(__file__).resolve().parent


@pytest.fixture
def toy(toy):
    """The suite's toy experiment, with `toy_progress` registered beside it for the CLI."""
    experiments.register("toy_progress", "_toy_progress_experiment")
    return toy


# --------------------------------------------------------------------------- killed runs

_CLI_RUN = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {tests_dir!r})
    from statrl_drake import experiments
    experiments.register("toy", "_toy_experiment")
    from statrl_drake.cli import main
    if __name__ == "__main__":
        sys.exit(main(sys.argv[1:]))
    """
)


def _session_processes(session: int) -> list[int]:
    """Live processes of a session (Linux /proc), zombies excluded."""
    found = []
    for entry in pathlib.Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] != "Z" and int(fields[3]) == session:
            found.append(int(entry.name))
    return found


def _read_until_eof(fd: int, timeout: float) -> tuple[bytes, bool]:
    """What the pipe ``fd`` carries until every writer closed it (True) or ``timeout``."""
    os.set_blocking(fd, False)
    data, deadline = b"", time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            chunk = os.read(fd, 65536)
        except BlockingIOError:
            time.sleep(0.05)
            continue
        if not chunk:
            return data, True
        data += chunk
    return data, False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killing_statrl_run_leaves_no_process_holding_its_output(toy, tmp_path, sig):
    script = tmp_path / "run_toy.py"
    script.write_text(_CLI_RUN.format(tests_dir=str(TESTS_DIR)))
    out = tmp_path / "run"
    argv = ["run", "toy", "--trials", "6", "--set", "sleep=2", "--workers", "2"]
    argv += ["--out", str(out), "--no-progress"]
    read_end, write_end = os.pipe()
    process = subprocess.Popen(
        [sys.executable, str(script), *argv],
        stdout=write_end,
        stderr=write_end,
        start_new_session=True,
    )
    os.close(write_end)
    try:
        deadline = time.monotonic() + 60
        while len(file_lines(out / "trials.jsonl")) < 1:  # workers are up and trials run
            assert process.poll() is None, "the run ended early"
            assert time.monotonic() < deadline, "no trial finished in 60 s"
            time.sleep(0.05)
        assert len(_session_processes(process.pid)) >= 3  # main, workers (and the tracker)
        process.send_signal(sig)  # the main process only, as a CI runner or `kill` does
        output, closed = _read_until_eof(read_end, timeout=15)
        process.wait(timeout=15)
        assert closed, f"something still holds the run's stdout/stderr: {output[-500:]!r}"
        assert _session_processes(process.pid) == []
    finally:
        os.close(read_end)
        kill_group(process)
    if sig == signal.SIGTERM:  # the clean path of Ctrl-C: a message, the 128 + signal code
        assert process.returncode == 128 + signal.SIGTERM
        assert b"terminated" in output and b"rerun to resume" in output
    kept = runner.read_trials(out / "trials.jsonl")
    assert 1 <= len(kept) < 6
    assert main(argv) == 0  # resumes
    assert sorted(runner.read_trials(out / "trials.jsonl")) == list(range(6))


def test_a_worker_whose_parent_is_gone_exits(tmp_path):
    """The fallback where PR_SET_PDEATHSIG is not available: a thread watching the parent."""
    code = textwrap.dedent(
        """
        import os, time
        from statrl_drake.lifetime import watch_parent
        watch_parent(os.getppid() + 10**6, interval=0.05)  # a parent that is not ours
        print("watching", flush=True)
        time.sleep(30)
        """
    )
    start = time.monotonic()
    process = subprocess.run([sys.executable, "-c", code], timeout=60, capture_output=True)
    assert process.stdout == b"watching\n", process.stderr
    assert process.returncode != 0 and time.monotonic() - start < 20


# --------------------------------------------------------------------------- the lock, outputs

_SLOW_PLOT_RUN = textwrap.dedent(
    """
    import sys, time
    sys.path.insert(0, {tests_dir!r})
    import _toy_experiment as toy
    from statrl_drake.runner import run_experiment
    plot = toy.plot
    def slow_plot(config, trials, summary, out_dir):
        time.sleep(3)
        return plot(config, trials, summary, out_dir)
    toy.plot = slow_plot
    run_experiment(toy, toy.Config(n_trials=2), out_dir={out_dir!r}, progress=False)
    """
)


def test_the_lock_is_held_until_the_last_output_is_written(toy, tmp_path):
    out = tmp_path / "run"
    script = _SLOW_PLOT_RUN.format(tests_dir=str(TESTS_DIR), out_dir=str(out))
    process = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not (out / "summary.json").exists():
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.02)
        with pytest.raises(runner.RunLockedError):  # while the first run plots
            run_quietly(toy, out, toy.Config(n_trials=2), fresh=True)
        assert process.wait(timeout=60) == 0
    finally:
        kill_group(process)
    assert (out / "toy.png").exists() and len(file_lines(out / "trials.jsonl")) == 2


def test_plot_and_artifacts_run_under_the_lock(toy, tmp_path, monkeypatch):
    fcntl = pytest.importorskip("fcntl")
    held = []

    def probe_lock():
        with open(tmp_path / ".lock", "w") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                held.append(True)
            else:
                held.append(False)
                fcntl.flock(handle, fcntl.LOCK_UN)

    plot, artifacts = toy.plot, toy.artifacts
    monkeypatch.setattr(toy, "plot", lambda *a: (probe_lock(), plot(*a))[1])
    monkeypatch.setattr(toy, "artifacts", lambda *a: (probe_lock(), artifacts(*a))[1])
    result = run_quietly(toy, tmp_path, n_trials=2)
    assert held == [True, True]
    assert result.figures == [tmp_path / "toy.png"] and result.artifacts == [tmp_path / "seeds.txt"]


def test_a_plot_killed_mid_write_leaves_the_previous_figure_whole(toy, tmp_path, monkeypatch):
    run_quietly(toy, tmp_path, n_trials=2)
    before = (tmp_path / "toy.png").read_bytes()

    def dies_mid_write(config, trials, summary, out_dir):
        (pathlib.Path(out_dir) / "toy.png").write_bytes(before[:100])
        raise KeyboardInterrupt  # the kill arriving half way through savefig

    monkeypatch.setattr(toy, "plot", dies_mid_write)
    with pytest.raises(KeyboardInterrupt):
        run_quietly(toy, tmp_path, n_trials=2)
    assert (tmp_path / "toy.png").read_bytes() == before
    assert json.loads((tmp_path / "summary.json").read_text())["n"] == 2
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == [".lock"]


def test_outputs_in_subdirectories_and_a_stale_staging_dir(toy, tmp_path, monkeypatch):
    (tmp_path / ".staging-left-by-a-kill").mkdir(parents=True)
    (tmp_path / ".staging-left-by-a-kill" / "toy.png").write_bytes(b"half")
    (tmp_path / ".staging-left-by-a-kill" / runner.STAGING_MARK).touch()  # the runner's mark

    def nested(config, trials, summary, out_dir):
        path = pathlib.Path(out_dir) / "figures" / "nested.txt"
        path.parent.mkdir()
        path.write_text("ok")
        return [path]

    monkeypatch.setattr(toy, "artifacts", nested)
    result = run_quietly(toy, tmp_path, n_trials=1)
    assert result.artifacts == [tmp_path / "figures" / "nested.txt"]
    assert (tmp_path / "figures" / "nested.txt").read_text() == "ok"
    assert not (tmp_path / ".staging-left-by-a-kill").exists()
    assert not list(tmp_path.glob("*.tmp"))
    (tmp_path / "plain").write_text("")  # the mode of a file written the ordinary way
    for name in ("summary.json", "config.json"):
        assert (tmp_path / name).stat().st_mode == (tmp_path / "plain").stat().st_mode


# --------------------------------------------------------------------------- bad input, exit 2


def _cli(toy, capsys, *argv) -> tuple[int, list[str]]:
    code = main(["run", "toy", "--no-progress", *argv])
    err = capsys.readouterr().err
    return code, [line for line in err.splitlines() if line.strip()]


def _one_error_line(lines: list[str]) -> str:
    assert len(lines) == 1 and lines[0].startswith("statrl: error: "), lines
    return lines[0]


@pytest.mark.parametrize(
    "damage",
    [
        lambda lines: lines.__setitem__(1, lines[1][:20]),  # a cut middle line
        lambda lines: lines.__setitem__(1, lines[1].replace('"seed"', '"sead"')),
        lambda lines: lines.__setitem__(1, lines[1].replace('"mean":', '"mean":NaN,"x":')),
        lambda lines: lines.__setitem__(2, lines[2].replace('"mean":', '"mean":Infinity,"x":')),
    ],
    ids=["cut", "schema", "nan-middle", "infinity-last-complete-line"],
)
def test_a_damaged_trials_file_is_one_line_exit_2_and_is_not_touched(toy, tmp_path, capsys, damage):
    out = ["--out", str(tmp_path), "--trials", "3"]
    assert main(["run", "toy", "--no-progress", *out]) == 0
    trials = tmp_path / "trials.jsonl"
    lines = file_lines(trials)
    damage(lines)
    trials.write_text("\n".join(lines) + "\n")
    before = trials.read_bytes()
    capsys.readouterr()
    code, err = _cli(toy, capsys, *out)
    assert code == 2
    line = _one_error_line(err)
    assert "trials.jsonl line" in line and "--fresh" in line and "fresh=True" not in line
    assert trials.read_bytes() == before


def test_a_nan_in_a_stored_record_is_refused_by_the_runner(toy, tmp_path):
    run_quietly(toy, tmp_path, n_trials=2)
    trials = tmp_path / "trials.jsonl"
    lines = file_lines(trials)
    lines[0] = lines[0].replace('"mean":', '"mean":NaN,"x":')
    trials.write_text("\n".join(lines) + "\n")
    with pytest.raises(runner.TrialsFileError, match="line 1 .*NaN"):
        run_quietly(toy, tmp_path, n_trials=2)


def test_out_naming_a_file_is_one_line_exit_2(toy, tmp_path, capsys):
    target = tmp_path / "a_file"
    target.write_text("keep me")
    for out in (target, target / "below"):
        code, err = _cli(toy, capsys, "--out", str(out))
        assert code == 2
        assert "not a directory" in _one_error_line(err)
    assert target.read_text() == "keep me"


@pytest.mark.parametrize(
    "error",
    [
        PermissionError(13, "Permission denied"),
        OSError(30, "Read-only file system"),
    ],
)
@pytest.mark.parametrize("where", ["mkdir", "lock"])
def test_an_unwritable_out_dir_is_one_line_exit_2(toy, tmp_path, capsys, monkeypatch, error, where):
    out = tmp_path / ("new" if where == "mkdir" else "existing")
    if where == "lock":
        out.mkdir()
        real_open = open

        def guarded_open(file, mode="r", *args, **kwargs):
            if str(file).startswith(str(out)) and any(c in mode for c in "wa+"):
                raise error
            return real_open(file, mode, *args, **kwargs)

        monkeypatch.setattr("builtins.open", guarded_open)
    else:

        def refuse(self, *args, **kwargs):
            raise error

        monkeypatch.setattr(pathlib.Path, "mkdir", refuse)
    code, err = _cli(toy, capsys, "--out", str(out))
    assert code == 2
    line = _one_error_line(err)
    assert str(out) in line and error.strerror in line


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_directory_is_one_line_exit_2(toy, tmp_path, capsys):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        code, err = _cli(toy, capsys, "--out", str(out))
    finally:
        out.chmod(0o700)
    assert code == 2 and "Permission denied" in _one_error_line(err)


@pytest.mark.parametrize(
    "setting, field",
    [("sleep=1e999", "sleep"), ("sleep=nan", "sleep"), ("n_draws=1e999", "n_draws")],
)
def test_a_non_finite_override_creates_nothing(toy, tmp_path, capsys, setting, field):
    out = tmp_path / "never"
    code, err = _cli(toy, capsys, "--set", setting, "--out", str(out))
    assert code == 2
    assert field in _one_error_line(err)
    assert not out.exists()


def test_a_non_finite_value_inside_a_tuple_override_creates_nothing(toy, tmp_path, capsys):
    out = tmp_path / "never"
    code, err = _cli(toy, capsys, "--set", "nan_seeds=[1, 1e999]", "--out", str(out))
    assert code == 2 and "nan_seeds" in _one_error_line(err)
    assert not out.exists()


def test_a_value_error_inside_summarize_is_not_called_bad_input(toy, tmp_path, monkeypatch):
    def broken(config, trials):
        raise ValueError("a bug in summarize")

    monkeypatch.setattr(toy, "summarize", broken)
    with pytest.raises(ValueError, match="a bug in summarize"):
        main(["run", "toy", "--no-progress", "--set", "n_draws=2", "--out", str(tmp_path)])


# --------------------------------------------------------------------------- progress


@pytest.fixture
def toy_progress(toy):
    return importlib.import_module("_toy_progress_experiment")


@pytest.mark.parametrize("workers", [1, 2])
def test_a_trial_reports_its_progress_to_the_runner(toy_progress, workers):
    config = toy_progress.Config(n_steps=4, step_sleep=0.01)
    seen = []
    results = runner.run_trials(
        toy_progress.run_trial,
        config,
        runner.trial_seeds(0, 3),
        workers=workers,
        progress=False,
        on_progress=lambda index, done, total: seen.append((index, done, total)),
    )
    assert sorted(results) == [0, 1, 2]
    for index in range(3):
        mine = [(done, total) for i, done, total in seen if i == index]
        assert mine and mine[-1] == (4, 4)  # the last report always arrives
        assert [done for done, _ in mine] == sorted(done for done, _ in mine)


def test_progress_reports_are_throttled(toy_progress):
    config = toy_progress.Config(n_steps=2000, step_sleep=0.0)
    seen = []
    runner.run_trials(
        toy_progress.run_trial,
        config,
        [1],
        progress=False,
        on_progress=lambda *report: seen.append(report),
    )
    assert 1 <= len(seen) <= 20 and seen[-1] == (0, 2000, 2000)


def test_every_trial_gets_a_progress_callable_even_with_nothing_shown(toy):
    """One signature: ``run_trial(config, seed, progress)``, whether a bar is shown or not."""
    calls = []

    def trial(config, seed, progress=None):
        calls.append(seed)
        progress(1, 1)  # a no-op here, never None
        return {"seed": seed}

    results = runner.run_trials(trial, None, [5, 6], progress=False)
    assert results == {0: {"seed": 5}, 1: {"seed": 6}}
    assert calls == [5, 6]


def test_a_two_argument_trial_fails_naming_the_progress_argument(toy):
    def old(config, seed):
        return {"seed": seed}

    with pytest.raises(runner.TrialError, match="unexpected keyword argument 'progress'"):
        runner.run_trials(old, None, [5], progress=False)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_the_bar_shows_a_running_trials_progress(toy, tmp_path, capsys, workers):
    args = ["run", "toy_progress", "--trials", "2", "--workers", workers, "--out", str(tmp_path)]
    args += ["--set", "n_steps=6", "--set", "step_sleep=0.2"]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "trial 0: " in err and "/6" in err


@pytest.fixture
def crashing_toy(monkeypatch: pytest.MonkeyPatch):
    """The remote toy, whose ``crash_seeds`` end their worker with ``os._exit(3)``."""
    monkeypatch.syspath_prepend(str(TESTS_DIR))
    return importlib.import_module("_toy_remote_experiment")


@pytest.mark.parametrize("workers", [1, 2])
def test_a_trial_that_kills_its_pool_worker_fails_alone(crashing_toy, tmp_path, workers):
    seeds = runner.trial_seeds(0, 5)
    config = crashing_toy.Config(n_trials=5, n_steps=2, crash_seeds=(seeds[1],))
    with pytest.raises(runner.TrialError, match=rf"trial 1 \(seed {seeds[1]}\)") as caught:
        run_quietly(crashing_toy, tmp_path / "run", config, workers=workers, backend="process")
    assert [failure.index for failure in caught.value.failures] == [1]
    assert "WorkerCrashedError" in caught.value.failures[0].error
    assert "exit code 3" in caught.value.failures[0].error
    records = [json.loads(line) for line in file_lines(tmp_path / "run" / "trials.jsonl")]
    assert sorted(r["index"] for r in records) == [0, 2, 3, 4]
    # the rerun trials are the ones a pool without the crash computes
    whole = run_quietly(
        crashing_toy, tmp_path / "whole", crashing_toy.Config(n_trials=5, n_steps=2)
    )
    assert {r["index"]: r["result"] for r in records} == {
        i: t for i, t in enumerate(whole.trials) if i != 1
    }
