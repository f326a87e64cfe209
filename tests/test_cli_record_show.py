"""load_run, `statrl record` and `statrl show` on finished runs (nothing is rerun)."""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np
import pytest

from statrl_drake import runner, runs
from statrl_drake.cli import main


@pytest.fixture(scope="module")
def fig9_6_run(tmp_path_factory) -> runner.RunResult:
    out = tmp_path_factory.mktemp("fig9_6")
    return runner.run_experiment("fig9_6", quick=True, out_dir=out, progress=False)


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    err = [line for line in err if not line.startswith("INFO:drake")]
    assert len(err) == 1 and err[0].startswith("statrl: error: "), err
    return err[0]


# ------------------------------------------------------------------ load_run
def test_load_run_gives_the_config_dataclass_trials_and_summary(fig9_6_run):
    run = runs.load_run(fig9_6_run.out_dir)
    from statrl_drake.experiments import fig9_6

    assert run.config == fig9_6.Config().quick()  # tuples come back as tuples
    assert isinstance(run.config.methods, tuple)
    assert run.trials == fig9_6_run.trials and run.indices == [0]
    assert run.summary == json.loads(fig9_6_run.summary_path.read_text())
    assert run.name == "fig9_6" and run.quick and run.root_seed == 0


def _copy_run(result: runner.RunResult, tmp_path: pathlib.Path) -> pathlib.Path:
    out = tmp_path / "copy"
    out.mkdir()
    for name in (runner.CONFIG_FILE, runner.TRIALS_FILE, runner.SUMMARY_FILE):
        (out / name).write_bytes((result.out_dir / name).read_bytes())
    return out


def test_load_run_gives_fields_added_since_their_defaults(fig9_6_run, tmp_path):
    out = _copy_run(fig9_6_run, tmp_path)
    stored = json.loads((out / runner.CONFIG_FILE).read_text())
    del stored["config"]["cma_popsize"]  # as written before Config had the field
    old_hash = runner._fields_hash("fig9_6", stored["config"])
    (out / runner.CONFIG_FILE).write_text(json.dumps(stored))
    record = json.loads((out / runner.TRIALS_FILE).read_text())
    (out / runner.TRIALS_FILE).write_text(json.dumps(dict(record, config_hash=old_hash)) + "\n")
    run = runs.load_run(out)
    assert run.config.cma_popsize == 6
    assert run.indices == [0] and run.trials == fig9_6_run.trials


def test_load_run_and_show_read_a_run_stored_under_the_old_module_path(
    fig9_6_run, tmp_path, capsys
):
    """Runs written before the experiments moved into statrl_drake.experiments store
    ``"module": "experiments.fig9_6"``; their registered name still finds the module."""
    out = _copy_run(fig9_6_run, tmp_path)
    stored = json.loads((out / runner.CONFIG_FILE).read_text())
    assert stored["module"] == "statrl_drake.experiments.fig9_6"
    (out / runner.CONFIG_FILE).write_text(json.dumps(dict(stored, module="experiments.fig9_6")))
    run = runs.load_run(out)
    assert run.module.__name__ == "statrl_drake.experiments.fig9_6"
    assert run.trials == fig9_6_run.trials
    assert main(["show", str(out)]) == 0
    assert "fig9_6" in capsys.readouterr().out


def test_load_run_refuses_fields_the_config_no_longer_has(fig9_6_run, tmp_path):
    out = _copy_run(fig9_6_run, tmp_path)
    stored = json.loads((out / runner.CONFIG_FILE).read_text())
    stored["config"]["retired"] = 1
    (out / runner.CONFIG_FILE).write_text(json.dumps(stored))
    with pytest.raises(runs.RunDirError, match="no longer has: retired"):
        runs.load_run(out)


def test_load_run_refuses_what_is_not_a_run(tmp_path):
    with pytest.raises(runs.RunDirError, match="not a run directory"):
        runs.load_run(tmp_path)
    (tmp_path / runner.CONFIG_FILE).write_text("{broken")
    with pytest.raises(runs.RunDirError, match="not readable"):
        runs.load_run(tmp_path)
    (tmp_path / runner.CONFIG_FILE).write_text(json.dumps({"config": {}, "module": "no.such"}))
    with pytest.raises(runs.RunDirError, match="cannot be loaded"):
        runs.load_run(tmp_path)


# -------------------------------------------------------------------- record
def test_record_writes_the_recording_the_run_made_without_rerunning(fig9_6_run, capsys):
    trials_before = fig9_6_run.trials_path.read_bytes()
    assert main(["record", str(fig9_6_run.out_dir)]) == 0
    path = fig9_6_run.out_dir / "fig9_6-trial0.html"
    assert f"recording: {path}" in capsys.readouterr().out
    assert path.read_bytes() == (fig9_6_run.out_dir / "fig9_6.html").read_bytes()
    assert fig9_6_run.trials_path.read_bytes() == trials_before
    assert not list(fig9_6_run.out_dir.glob(runner.STAGING_PREFIX + "*"))


def test_record_writes_to_out(fig9_6_run, tmp_path):
    out = tmp_path / "sub" / "reach.html"
    assert main(["record", str(fig9_6_run.out_dir), "--trial", "0", "--out", str(out)]) == 0
    assert out.read_bytes().startswith(b"<") and out.stat().st_size > 1000


def test_record_refuses_an_unfinished_trial(fig9_6_run, capsys):
    assert main(["record", str(fig9_6_run.out_dir), "--trial", "3"]) == 2
    assert "no finished trial 3 (finished: 0)" in _one_error_line(capsys)


def test_record_refuses_an_experiment_without_a_hook(tmp_path, capsys):
    runner.run_experiment("fig1_8", quick=True, out_dir=tmp_path, progress=False)
    assert main(["record", str(tmp_path)]) == 2
    assert "fig1_8 (statrl_drake.experiments.fig1_8) has no record hook" in _one_error_line(capsys)


def test_record_and_show_refuse_a_directory_that_is_not_a_run(tmp_path, capsys):
    for command in ("record", "show"):
        assert main([command, str(tmp_path)]) == 2
        assert "is not a run directory" in _one_error_line(capsys)


def test_the_classic_lspi_hook_records_every_task(tmp_path):
    from statrl_drake.experiments import classic_lspi

    config = dataclasses.replace(classic_lspi.Config(), tasks=("pendulum", "mountain_car"))
    trial = {
        task: {"theta": np.zeros(classic_lspi.features_for(task).n_features), "tau": 1.0}
        for task in config.tasks
    }
    paths = classic_lspi.record(config, trial, None, tmp_path / "lspi.html")
    assert [p.name for p in paths] == ["lspi-pendulum.html", "lspi-mountain_car.html"]
    assert all(p.stat().st_size > 1000 for p in paths)
    single = dataclasses.replace(config, tasks=("pendulum",))
    assert classic_lspi.record(single, trial, None, tmp_path / "one.html") == [
        tmp_path / "one.html"
    ]


# ---------------------------------------------------------------------- show
def test_show_prints_the_final_means_per_method(fig9_6_run, capsys):
    assert main(["show", str(fig9_6_run.out_dir)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("fig9_6: 1 trial, root seed 0")
    summary = fig9_6_run.summary
    for method in ("iw_pgpe_ob", "pgpe_ob", "cma_es"):
        mean = summary["final_mean"][method] if "final_mean" in summary else None
        mean = summary[method]["final_mean"] if mean is None else mean
        assert f"  {method}" in out and f"{mean:.4g}" in out


def test_show_prints_claims_and_improvements_with_their_verdicts():
    paired = {"claim": "A ends above B", "a": "a", "b": "b", "n_runs": 10,
              "mean_difference": 0.25, "se_difference": 0.05, "t": 5.0, "p_value": 0.0004,
              "alpha": 0.05, "verdict": "supported"}  # fmt: skip
    best = {"claim": "A is the best", "candidate": "a", "verdict": "not significant",
            "comparisons": [dict(paired, claim="a > c", verdict="contradicted")]}  # fmt: skip
    summary = {
        "a": {"final_mean": 1.5, "final_se": 0.25},
        "b": {"final_mean": 1.25, "final_se": 0.5},
        "claims": [paired, best],
        "improvement": {"a": dict(paired, claim="A improves", verdict="not significant")},
        "meta": {"experiment": "demo", "n_trials": 10, "root_seed": 3, "config_hash": "abc"},
    }
    text = runs.format_summary(summary)
    lines = text.splitlines()
    assert lines[0] == "demo: 10 trials, root seed 3, config abc"
    assert "  a  1.5 ± 0.25" in lines and "  b  1.25 ± 0.5" in lines
    assert (
        "  supported        A ends above B  (difference 0.25 ± 0.05, p = 0.0004, 10 runs)" in lines
    )
    assert "  not significant  A is the best" in lines
    assert any(line.startswith("      contradicted     a > c") for line in lines)
    assert lines[lines.index("improvement (final against start, paired by run)") + 1].startswith(
        "  not significant  A improves"
    )


def test_show_prints_yes_no_claims_and_says_when_there_is_nothing_to_tabulate():
    text = runs.format_summary({"claims": {"holds": {"x_beats_y": True, "z": False}}})
    assert "  holds            holds.x_beats_y" in text
    assert "  does not hold    holds.z" in text
    assert "its keys: G, H" in runs.format_summary({"G": 1, "H": 2})


def test_show_refuses_a_run_without_a_summary(fig9_6_run, tmp_path, capsys):
    out = _copy_run(fig9_6_run, tmp_path)
    (out / runner.SUMMARY_FILE).unlink()
    assert main(["show", str(out)]) == 2
    assert "no summary.json yet (1 of 1 trials finished)" in _one_error_line(capsys)


def test_show_prints_curve_ends_and_claims_given_by_name():
    unpaired = {"claim": "noise lowers A", "a": "clean", "b": "noisy", "n_runs": [50, 40],
                "mean_difference": 5.5, "se_difference": 1.25, "p_value": 0.001,
                "verdict": "supported"}  # fmt: skip
    summary = {
        "returns": {"clean": {"a": [0.0, 2.0, 3.5]}, "noisy": {"a": [0.0, 1.0, 1.5]}},
        "returns_se": {"clean": {"a": [0.1, 0.2, 0.25]}, "noisy": {"a": [0.1, 0.2, 0.5]}},
        "claims": {"noisy_lowers_a": unpaired},
    }
    lines = runs.format_summary(summary).splitlines()
    assert "  clean/a  3.5 ± 0.25" in lines and "  noisy/a  1.5 ± 0.5" in lines
    assert (
        "  supported        noise lowers A  (difference 5.5 ± 1.25, p = 0.001, 50 + 40 runs)"
        in lines
    )
