"""The reference results stored in ``results/``: each still matches its experiment's protocol
(or is marked stale with a reason), and reads back with ``load_run`` and ``statrl show``."""

from __future__ import annotations

import pathlib

import pytest

from statrl_drake import cli, load_run, report

RESULTS = pathlib.Path(__file__).resolve().parent.parent / "results"
STORED = [p.name for p in report._experiment_dirs(RESULTS)]
FINISHED = [name for name in STORED if (RESULTS / name / "summary.json").is_file()]
"""Runs with a summary; the others are partial (cut off, or being run right now)."""


def test_the_results_folder_has_stored_runs_and_a_manifest():
    assert STORED, f"no stored runs in {RESULTS}"
    manifest = report.read_manifest(RESULTS)
    missing = sorted(set(FINISHED) - set(manifest["entries"]))
    assert not missing, f"stored runs the manifest results/index.json does not name: {missing}"


def test_every_stored_result_matches_its_protocol_or_is_marked_stale():
    problems = [c for c in report.check_results(RESULTS) if c.problem]
    assert not problems, "stored results that no longer match their experiment's Config:\n" + (
        "\n".join(f"{c.name}: {c.status}: {c.details}" for c in problems)
        + "\nrerun them (statrl run NAME --out results/NAME --fresh) or mark them "
        '"stale": "reason" in results/index.json'
    )


@pytest.mark.parametrize("name", STORED)
def test_a_stored_result_loads(name):
    run = load_run(RESULTS / name)
    assert not run.quick and not run.warnings, run.warnings
    if run.summary is not None:
        assert run.indices == list(range(run.config.n_trials))
        assert run.summary["meta"]["n_trials"] == run.config.n_trials


@pytest.mark.parametrize("name", FINISHED)
def test_statrl_show_prints_a_stored_result(name, capsys):
    assert cli.main(["show", str(RESULTS / name)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{load_run(RESULTS / name).name}: ")
