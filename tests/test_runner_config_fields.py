"""Resuming a run whose stored config predates a field the experiment's Config has gained."""

from __future__ import annotations

import json
import pathlib

import pytest
from _helpers import run_quietly

from statrl_drake import protocol, runner


def _as_if_written_before(out_dir: pathlib.Path, drop=(), add=None) -> str:
    """Make ``out_dir`` look written by a version of the toy whose Config lacked the fields
    ``drop`` and had the fields ``add``: its config.json and the hash its trials carry."""
    config_path = out_dir / runner.CONFIG_FILE
    stored = json.loads(config_path.read_text())
    fields = {k: v for k, v in stored["config"].items() if k not in drop} | (add or {})
    old_hash = protocol.fields_hash("toy", fields)
    stored["config"], stored["config_hash"] = fields, old_hash
    config_path.write_text(json.dumps(stored))
    trials_path = out_dir / runner.TRIALS_FILE
    lines = []
    for line in trials_path.read_text().splitlines():
        record = json.loads(line)
        record["config_hash"] = old_hash
        lines.append(json.dumps(record, sort_keys=True, separators=(",", ":")))
    trials_path.write_text("\n".join(lines) + "\n")
    return old_hash


def test_a_stored_config_lacking_a_field_counts_as_having_its_default(toy, tmp_path):
    side = tmp_path / "side.log"
    config = toy.Config(n_trials=3, side_log=str(side))
    first = run_quietly(toy, tmp_path / "run", config)
    old_hash = _as_if_written_before(tmp_path / "run", drop=("nan_seeds",))
    assert old_hash != runner.config_hash("toy", config)
    side.unlink()
    resumed = run_quietly(toy, tmp_path / "run", config, n_trials=4)
    assert len(side.read_text().split()) == 1  # only the new trial 3 was computed
    assert resumed.trials[:3] == first.trials
    digest = runner.config_hash("toy", config)
    records = runner.read_trials(tmp_path / "run" / runner.TRIALS_FILE)
    assert {record["config_hash"] for record in records.values()} == {digest}
    stored = json.loads((tmp_path / "run" / runner.CONFIG_FILE).read_text())
    assert stored["config"]["nan_seeds"] == [] and stored["config_hash"] == digest
    run_quietly(toy, tmp_path / "run", config, n_trials=4)  # and it resumes again
    assert len(side.read_text().split()) == 1


def test_a_new_field_away_from_its_default_still_refuses(toy, tmp_path):
    run_quietly(toy, tmp_path, toy.Config(n_trials=2))
    _as_if_written_before(tmp_path, drop=("nan_seeds",))
    with pytest.raises(
        runner.ResumeMismatchError, match=r"fields differ: nan_seeds: \[\] -> \[7\]"
    ):
        run_quietly(toy, tmp_path, toy.Config(n_trials=2, nan_seeds=(7,)))


def test_a_stored_field_the_config_no_longer_has_still_refuses(toy, tmp_path):
    run_quietly(toy, tmp_path, toy.Config(n_trials=2))
    _as_if_written_before(tmp_path, add={"retired": 5})
    with pytest.raises(runner.ResumeMismatchError, match=r"fields differ: retired: 5 -> None"):
        run_quietly(toy, tmp_path, toy.Config(n_trials=2))


def test_complete_config_fields_fills_defaults_only_where_missing(toy):
    stored = {"n_trials": 2, "n_draws": 5, "gone": 1}
    completed = runner.complete_config_fields(stored, toy.Config)
    assert completed == {"n_trials": 2, "n_draws": 5, "gone": 1, "sleep": 0.0,
                         "side_log": "", "nan_seeds": []}  # fmt: skip
    assert stored == {"n_trials": 2, "n_draws": 5, "gone": 1}
