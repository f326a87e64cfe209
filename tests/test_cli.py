"""Tests of the `statrl` command (statrl_drake.cli) and the experiment registry."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from statrl_drake import experiments, runner
from statrl_drake.cli import main


@pytest.fixture
def toy(toy):
    """The suite's toy experiment, with a missing module registered as `ghost` beside it."""
    experiments.register("ghost", "experiments._no_such_experiment")
    return toy


def test_list_shows_what_each_experiment_reproduces(toy, capsys):
    assert main(["list"]) == 0
    out, err = capsys.readouterr()
    assert "toy" in out and toy.REPRODUCES in out
    assert "ghost" not in out and "skipping ghost" in err


def test_list_skips_registered_modules_that_do_not_exist_yet(toy, capsys, monkeypatch):
    monkeypatch.setattr(experiments, "EXPERIMENTS", ("_not_written_yet",))
    assert main(["list"]) == 0
    out, err = capsys.readouterr()
    assert "_not_written_yet" in err and "does not exist" in err
    assert "toy" in out


def test_run_quick_writes_to_runs_name_quick(toy, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "toy", "--quick", "--no-progress"]) == 0
    out_dir = tmp_path / "runs" / "toy-quick"
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["meta"]["quick"] is True and summary["n"] == 2
    out = capsys.readouterr().out
    assert "summary.json" in out and "toy.png" in out


def test_run_options_reach_the_runner(toy, tmp_path, capsys):
    out_dir = tmp_path / "out"
    args = ["run", "toy", "--trials", "3", "--seed", "5", "--out", str(out_dir), "--workers", "2"]
    assert main(args) == 0
    meta = json.loads((out_dir / "summary.json").read_text())["meta"]
    assert meta["n_trials"] == 3 and meta["root_seed"] == 5 and meta["quick"] is False
    seeds = [json.loads(line)["seed"] for line in (out_dir / "trials.jsonl").read_text().split()]
    assert sorted(seeds) == sorted(runner.trial_seeds(5, 3))
    assert "toy.png" in capsys.readouterr().out  # the runner's own report, with progress on


def test_default_out_dir_without_quick(toy, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "toy", "--trials", "1", "--no-progress"]) == 0
    assert (tmp_path / "runs" / "toy" / "summary.json").exists()


def test_a_dotted_module_path_runs_without_registering(toy, tmp_path, monkeypatch):
    package = tmp_path / "toypkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "exp.py").write_text("from _toy_experiment import *  # noqa: F403\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert (
        main(["run", "toypkg.exp", "--quick", "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    )
    assert (tmp_path / "o" / "summary.json").exists()


def test_config_mismatch_says_use_fresh(toy, tmp_path, capsys):
    out = ["--out", str(tmp_path), "--no-progress"]
    assert main(["run", "toy", "--quick", *out]) == 0
    assert main(["run", "toy", *out]) == 2
    err = capsys.readouterr().err
    assert "another config" in err and "--fresh" in err and "fresh=True" not in err
    assert main(["run", "toy", "--fresh", *out]) == 0


def test_a_failing_trial_exits_1_naming_it(toy, tmp_path, capsys, monkeypatch):
    seed = runner.trial_seeds(0, 2)[1]
    monkeypatch.setenv("STATRL_TOY_FAIL_SEEDS", str(seed))
    assert main(["run", "toy", "--quick", "--out", str(tmp_path), "--no-progress"]) == 1
    assert f"trial 1 (seed {seed})" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "nope"], "unknown experiment 'nope'; available: "),
        (["run", "ghost"], "does not exist"),
        (["run", "toy", "--trials", "0"], "expected an integer >= 1, got 0"),
        (["run", "toy", "--workers", "many"], "expected an integer, got 'many'"),
        (["run", "toy", "--seed", "-3"], "expected an integer >= 0, got -3"),
        (["run"], "NAME"),
        (["frobnicate"], "invalid choice"),
        ([], "COMMAND"),
    ],
)
def test_bad_input_exits_2_with_a_message(toy, capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    if argv[:2] == ["run", "nope"]:
        assert "toy" in err and all(name in err for name in experiments.EXPERIMENTS)


def test_help_exits_0(capsys):
    assert main(["--help"]) == 0
    assert "statrl" in capsys.readouterr().out


def test_registry_resolves_names_and_dotted_paths(toy):
    first = experiments.module_path(experiments.EXPERIMENTS[0])
    assert first.startswith("statrl_drake.experiments.")
    assert experiments.module_path("toy") == "_toy_experiment"
    assert experiments.module_path("a.b") == "a.b"
    with pytest.raises(experiments.UnknownExperimentError, match="unknown experiment 'zz'"):
        experiments.module_path("zz")
    with pytest.raises(ValueError, match="already a registered book experiment"):
        experiments.register(experiments.EXPERIMENTS[0], "x.y")


def test_an_import_error_inside_a_module_is_not_hidden(toy, tmp_path, monkeypatch):
    (tmp_path / "broken_experiment.py").write_text("import _no_such_dependency\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    experiments.register("broken", "broken_experiment")
    with pytest.raises(ModuleNotFoundError) as caught:
        experiments.load("broken")
    assert not isinstance(caught.value, experiments.ExperimentNotAvailableError)


def test_module_entry_point_runs_in_a_subprocess(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    process = subprocess.run(
        [sys.executable, "-m", "statrl_drake.cli", "run", "no_such_thing"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=60,
    )
    assert process.returncode == 2
    assert "unknown experiment 'no_such_thing'" in process.stderr
