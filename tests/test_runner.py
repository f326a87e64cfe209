"""Tests of statrl_drake.runner on the toy experiment in tests/_toy_experiment.py."""

from __future__ import annotations

import dataclasses
import json
import pathlib
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from _helpers import file_lines, kill_group, run_quietly

from statrl_drake import runner

TESTS_DIR = pathlib.Path(__file__).resolve().parent


def _without_meta(summary: dict) -> dict:
    return {key: value for key, value in summary.items() if key != "meta"}


# --------------------------------------------------------------------------- seeds


def test_trial_seeds_do_not_depend_on_the_number_of_trials():
    assert runner.trial_seeds(7, 3) == runner.trial_seeds(7, 10)[:3]
    expected = [
        int(np.random.SeedSequence(7, spawn_key=(i,)).generate_state(1, np.uint32)[0])
        for i in range(10)
    ]
    assert runner.trial_seeds(7, 10) == expected
    assert runner.trial_seeds(8, 10) != expected
    assert len(set(expected)) == 10


@pytest.mark.parametrize("root_seed, n", [(-1, 3), (0, -1), (1.5, 3), (True, 3)])
def test_trial_seeds_reject_bad_arguments(root_seed, n):
    with pytest.raises(ValueError, match="root_seed|n_trials"):
        runner.trial_seeds(root_seed, n)


# --------------------------------------------------------------------------- JSON


def test_to_json_value_converts_numpy():
    value = {"a": np.arange(3), "b": np.float32(0.5), "c": (np.int64(2), True, None), "d": "x"}
    converted = runner.to_json_value(value)
    assert converted == {"a": [0, 1, 2], "b": 0.5, "c": [2, True, None], "d": "x"}
    assert type(converted["c"][0]) is int
    assert json.loads(json.dumps(converted)) == converted


@pytest.mark.parametrize(
    "value, error, where",
    [
        ({"x": [1.0, float("nan")]}, ValueError, r"result\['x'\]\[1\] is nan"),
        ({"x": np.array([np.inf])}, ValueError, r"result\['x'\]\[0\] is inf"),
        ({3: 1.0}, TypeError, "key 3 of type int"),
        ({"x": object()}, TypeError, r"result\['x'\] has type object"),
    ],
)
def test_to_json_value_rejects_what_json_cannot_hold(value, error, where):
    with pytest.raises(error, match=where):
        runner.to_json_value(value)


def test_config_hash_ignores_n_trials_only(toy):
    config = toy.Config()
    assert runner.config_hash("toy", config) == runner.config_hash(
        "toy", dataclasses.replace(config, n_trials=99)
    )
    assert runner.config_hash("toy", config) != runner.config_hash(
        "toy", dataclasses.replace(config, n_draws=4)
    )
    assert runner.config_hash("toy", config) != runner.config_hash("other", config)


# --------------------------------------------------------------------------- run_trials


def test_run_trials_returns_results_by_index(toy):
    seen = []
    results = runner.run_trials(
        toy.run_trial,
        toy.Config(),
        [11, 12],
        indices=[5, 2],
        progress=False,
        on_result=lambda index, seed, result, seconds: seen.append((index, seed)),
    )
    assert list(results) == [2, 5]
    assert results[5]["seed"] == 11 and results[2]["seed"] == 12
    assert seen == [(5, 11), (2, 12)]
    assert isinstance(results[2]["draws"], list)


def test_run_trials_rejects_bad_arguments(toy):
    with pytest.raises(ValueError, match="indices has 1 entries, expected 2"):
        runner.run_trials(toy.run_trial, toy.Config(), [1, 2], indices=[0], progress=False)
    with pytest.raises(ValueError, match="workers must be an int >= 1, got 0"):
        runner.run_trials(toy.run_trial, toy.Config(), [1], workers=0, progress=False)


# --------------------------------------------------------------------------- run_experiment


def test_run_writes_trials_config_summary_and_figures(toy, tmp_path):
    result = run_quietly(toy, tmp_path, n_trials=3, root_seed=4)
    records = [json.loads(line) for line in file_lines(tmp_path / "trials.jsonl")]
    seeds = runner.trial_seeds(4, 3)
    assert sorted(r["index"] for r in records) == [0, 1, 2]
    assert all(set(r) == {"config_hash", "index", "result", "seconds", "seed"} for r in records)
    assert [r["seed"] for r in sorted(records, key=lambda r: r["index"])] == seeds
    assert [trial["seed"] for trial in result.trials] == seeds

    text = (tmp_path / "summary.json").read_text()
    summary = json.loads(text)
    assert list(summary) == sorted(summary)
    assert summary == result.summary
    meta = summary["meta"]
    assert meta["experiment"] == "toy" and meta["n_trials"] == 3 and meta["root_seed"] == 4
    assert meta["quick"] is False and meta["version"] and meta["elapsed_seconds"] >= 0
    assert summary["n"] == 3

    config = json.loads((tmp_path / "config.json").read_text())
    assert config["config"]["n_trials"] == 3 and config["config_hash"] == meta["config_hash"]
    assert result.figures == [tmp_path / "toy.png"] and result.figures[0].stat().st_size > 0
    assert result.artifacts == [tmp_path / "seeds.txt"]
    assert result.trials_path == tmp_path / "trials.jsonl"
    assert result.summary_path == tmp_path / "summary.json"


def test_same_root_seed_gives_same_trials(toy, tmp_path):
    first = run_quietly(toy, tmp_path / "a", root_seed=3)
    second = run_quietly(toy, tmp_path / "b", root_seed=3)
    other = run_quietly(toy, tmp_path / "c", root_seed=4)
    assert first.trials == second.trials
    assert _without_meta(first.summary) == _without_meta(second.summary)
    assert first.trials != other.trials


def test_serial_equals_parallel(toy, tmp_path):
    serial = run_quietly(toy, tmp_path / "serial", n_trials=4, root_seed=2)
    parallel = run_quietly(toy, tmp_path / "parallel", n_trials=4, root_seed=2, workers=2)
    assert serial.trials == parallel.trials
    assert _without_meta(serial.summary) == _without_meta(parallel.summary)


def test_quick_applies_config_quick(toy, tmp_path):
    result = run_quietly(toy, tmp_path, quick=True)
    assert len(result.trials) == 2 and len(result.trials[0]["draws"]) == 1
    assert result.summary["meta"]["quick"] is True


def test_rerun_recomputes_nothing(toy, tmp_path):
    config = toy.Config(n_trials=4, side_log=str(tmp_path / "side.log"))
    first = run_quietly(toy, tmp_path / "run", config)
    second = run_quietly(toy, tmp_path / "run", config)
    assert len(file_lines(tmp_path / "side.log")) == 4
    assert len(file_lines(tmp_path / "run" / "trials.jsonl")) == 4
    assert first.trials == second.trials


def test_more_trials_extend_a_run(toy, tmp_path):
    config = toy.Config(side_log=str(tmp_path / "side.log"))
    run_quietly(toy, tmp_path / "run", config, n_trials=3)
    extended = run_quietly(toy, tmp_path / "run", config, n_trials=5)
    assert len(file_lines(tmp_path / "side.log")) == 5
    assert extended.trials == run_quietly(toy, tmp_path / "whole", n_trials=5).trials
    fewer = run_quietly(toy, tmp_path / "run", config, n_trials=2)
    assert fewer.trials == extended.trials[:2]
    assert len(file_lines(tmp_path / "run" / "trials.jsonl")) == 5


def test_truncated_last_line_is_ignored_and_recomputed(toy, tmp_path, capsys):
    config = toy.Config(n_trials=4, side_log=str(tmp_path / "side.log"))
    whole = run_quietly(toy, tmp_path / "run", config)
    trials_path = tmp_path / "run" / "trials.jsonl"
    text = trials_path.read_text()
    last = text.splitlines()[-1]
    trials_path.write_text(text[: len(text) - len(last) // 2 - 1])  # cut the last line in half
    resumed = run_quietly(toy, tmp_path / "run", config)
    assert "truncated" in capsys.readouterr().err
    assert resumed.trials == whole.trials
    assert len(file_lines(tmp_path / "side.log")) == 5  # the cut trial only
    assert json.loads(last)["seed"] == int(file_lines(tmp_path / "side.log")[-1])
    assert all(json.loads(line) for line in file_lines(trials_path))
    assert len(file_lines(trials_path)) == 4


def test_last_record_without_newline_is_kept(toy, tmp_path):
    config = toy.Config(n_trials=3, side_log=str(tmp_path / "side.log"))
    whole = run_quietly(toy, tmp_path / "run", config)
    trials_path = tmp_path / "run" / "trials.jsonl"
    trials_path.write_text(trials_path.read_text().rstrip("\n"))
    assert run_quietly(toy, tmp_path / "run", config).trials == whole.trials
    assert len(file_lines(tmp_path / "side.log")) == 3
    assert trials_path.read_text().endswith("}\n")


def test_damaged_middle_line_raises(toy, tmp_path):
    run_quietly(toy, tmp_path, n_trials=3)
    lines = file_lines(tmp_path / "trials.jsonl")
    lines[1] = lines[1][:10]
    (tmp_path / "trials.jsonl").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match="line 2 is not a valid trial record"):
        run_quietly(toy, tmp_path, n_trials=3)


def test_config_mismatch_raises_unless_fresh(toy, tmp_path):
    run_quietly(toy, tmp_path, toy.Config(n_draws=3), n_trials=2)
    with pytest.raises(runner.ResumeMismatchError, match=r"n_draws: 3 -> 4.*fresh"):
        run_quietly(toy, tmp_path, toy.Config(n_draws=4), n_trials=2)
    assert len(file_lines(tmp_path / "trials.jsonl")) == 2  # nothing mixed in
    result = run_quietly(toy, tmp_path, toy.Config(n_draws=4), n_trials=2, fresh=True)
    assert len(result.trials[0]["draws"]) == 4
    assert len(file_lines(tmp_path / "trials.jsonl")) == 2


def test_root_seed_mismatch_raises(toy, tmp_path):
    run_quietly(toy, tmp_path, n_trials=2, root_seed=0)
    with pytest.raises(runner.ResumeMismatchError, match="another root seed"):
        run_quietly(toy, tmp_path, n_trials=2, root_seed=1)


@pytest.mark.parametrize("workers", [1, 2])
def test_failing_trial_is_named_and_the_others_are_kept(toy, tmp_path, monkeypatch, workers):
    seeds = runner.trial_seeds(0, 4)
    monkeypatch.setenv("STATRL_TOY_FAIL_SEEDS", str(seeds[2]))
    config = toy.Config(n_trials=4, side_log=str(tmp_path / "side.log"))
    with pytest.raises(runner.TrialError, match=rf"trial 2 \(seed {seeds[2]}\)") as caught:
        run_quietly(toy, tmp_path / "run", config, workers=workers)
    assert [failure.index for failure in caught.value.failures] == [2]
    assert "toy failure" in str(caught.value)
    records = [json.loads(line) for line in file_lines(tmp_path / "run" / "trials.jsonl")]
    assert sorted(r["index"] for r in records) == [0, 1, 3]
    assert not (tmp_path / "run" / "summary.json").exists()

    monkeypatch.delenv("STATRL_TOY_FAIL_SEEDS")
    result = run_quietly(toy, tmp_path / "run", config, workers=workers)
    assert file_lines(tmp_path / "side.log")[-1] == str(seeds[2])
    assert len(file_lines(tmp_path / "side.log")) == 4
    assert result.trials == run_quietly(toy, tmp_path / "whole", n_trials=4).trials


def test_nan_in_a_result_is_rejected(toy, tmp_path):
    seed = runner.trial_seeds(0, 2)[1]
    with pytest.raises(runner.TrialError, match=r"trial 1 .*result\['mean'\] is nan"):
        run_quietly(toy, tmp_path, toy.Config(n_trials=2, nan_seeds=(seed,)))
    assert len(file_lines(tmp_path / "trials.jsonl")) == 1


def test_a_locked_out_dir_is_refused(toy, tmp_path):
    fcntl = pytest.importorskip("fcntl")
    with open(tmp_path / ".lock", "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        with pytest.raises(runner.RunLockedError, match="in use by another run"):
            run_quietly(toy, tmp_path, n_trials=1)
    run_quietly(toy, tmp_path, n_trials=1)


def test_bad_arguments_are_named(toy, tmp_path):
    with pytest.raises(ValueError, match="n_trials must be an int >= 1, got 0"):
        run_quietly(toy, tmp_path, n_trials=0)
    with pytest.raises(ValueError, match="workers must be an int >= 1, got 0"):
        run_quietly(toy, tmp_path, workers=0)
    with pytest.raises(ValueError, match="root_seed must be an int >= 0, got -1"):
        run_quietly(toy, tmp_path, root_seed=-1)
    with pytest.raises(TypeError, match="config must be a _toy_experiment.Config, got dict"):
        run_quietly(toy, tmp_path, {"n_trials": 2})
    with pytest.raises(runner.ExperimentProtocolError, match="lacks Config, run_trial, summ"):
        run_quietly(json, tmp_path)


# --------------------------------------------------------------------------- kill and resume

_KILLED_RUN = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {tests_dir!r})
    import _toy_experiment as toy
    from statrl_drake.runner import run_experiment
    config = toy.Config(n_trials=8, sleep=0.25, side_log={side_log!r})
    run_experiment(toy, config, out_dir={out_dir!r}, workers={workers}, progress=False)
    """
)


def _start_killable_run(tmp_path: pathlib.Path, workers: int) -> subprocess.Popen:
    script = _KILLED_RUN.format(
        tests_dir=str(TESTS_DIR),
        side_log=str(tmp_path / "side.log"),
        out_dir=str(tmp_path / "run"),
        workers=workers,
    )
    # A new session, so that the kill reaches this run's workers and nothing else.
    return subprocess.Popen([sys.executable, "-c", script], start_new_session=True)


def _wait_for_lines(path: pathlib.Path, n: int, process: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while len(file_lines(path)) < n:
        if process.poll() is not None:
            pytest.fail(f"the run exited with {process.returncode} before writing {n} trials")
        if time.monotonic() > deadline:
            pytest.fail(f"the run wrote fewer than {n} trials in {timeout} s")
        time.sleep(0.02)


@pytest.mark.parametrize("workers", [1, 2])
def test_resume_after_sigkill_loses_and_repeats_nothing(toy, tmp_path, workers):
    process = _start_killable_run(tmp_path, workers)
    trials_path = tmp_path / "run" / "trials.jsonl"
    try:
        _wait_for_lines(trials_path, 3, process, timeout=60)
    finally:
        kill_group(process)
    kept = runner.read_trials(trials_path)
    assert 3 <= len(kept) < 8
    computed_before = len(file_lines(tmp_path / "side.log"))

    config = toy.Config(n_trials=8, sleep=0.25, side_log=str(tmp_path / "side.log"))
    resumed = run_quietly(toy, tmp_path / "run", config, workers=workers)
    recomputed = [int(seed) for seed in file_lines(tmp_path / "side.log")[computed_before:]]
    seeds = runner.trial_seeds(0, 8)
    assert sorted(recomputed) == sorted(seeds[i] for i in range(8) if i not in kept)
    assert sorted(runner.read_trials(trials_path)) == list(range(8))
    assert resumed.trials == run_quietly(toy, tmp_path / "whole", n_trials=8).trials


def test_apply_overrides_converts_and_rejects():
    import dataclasses as dc

    from statrl_drake.runner import apply_overrides

    @dc.dataclass
    class C:
        n_trials: int = 2
        rate: float = 0.1
        methods: tuple = ("a", "b")
        name: str = "x"
        flag: bool = False

    c = apply_overrides(C(), {"n_trials": "5", "rate": "1", "methods": "['a']", "name": "y"})
    assert c == C(n_trials=5, rate=1.0, methods=("a",), name="y")
    assert apply_overrides(C(), {"flag": "True"}).flag is True
    assert apply_overrides(C(), {"methods": "a, c"}).methods == ("a", "c")
    for bad in ({"n_trials": "2.5"}, {"nope": "1"}, {"rate": "fast"}, {"flag": "1"}):
        with pytest.raises(ValueError):
            apply_overrides(C(), bad)
