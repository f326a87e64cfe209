"""``statrl report``: the reproduction page, its claim counts and the staleness check."""

from __future__ import annotations

import json
import pathlib

import pytest

from statrl_drake import _report_page, cli, report, runner


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> pathlib.Path:
    """A results folder with one complete run of fig1_8 (its full protocol: one trial of
    a fraction of a second) and one partial run of fig4_2 (3 of 50 trials, a variant)."""
    root = tmp_path_factory.mktemp("results")
    runner.run_experiment("fig1_8", out_dir=root / "fig1_8", progress=False)
    runner.run_experiment(
        "fig4_2", out_dir=root / "fig4_2", n_trials=3, progress=False,
        overrides={"n_folds": 4},
    )  # fmt: skip
    # as if a run of all 50 had been cut off after 3: config.json asks for 50, no summary
    config_path = root / "fig4_2" / "config.json"
    stored = json.loads(config_path.read_text())
    stored["config"]["n_trials"] = 50
    config_path.write_text(json.dumps(stored))
    (root / "fig4_2" / "summary.json").unlink()
    manifest = {
        "entries": {
            "fig1_8": {"experiment": "fig1_8", "commit": "abc1234", "cpu_seconds": 2.5,
                       "cpu_trials": 1},
            "fig4_2": {"experiment": "fig4_2", "set": {"n_folds": "4"},
                       "variant": "4-fold IWCV"},
        },
        "pending": {"fig5_7": "500 runs at ~34 CPU s each"},
    }  # fmt: skip
    (root / report.MANIFEST).write_text(json.dumps(manifest))
    return root


def test_claim_outcomes():
    assert report.claim_outcome({"verdict": "supported"}) == "reproduced"
    assert report.claim_outcome({"verdict": "contradicted"}) == "not reproduced"
    assert report.claim_outcome({"verdict": "not significant", "mean_difference": 0.2}) == "partly"
    assert (
        report.claim_outcome({"verdict": "not significant", "mean_difference": -0.2})
        == "not reproduced"
    )
    assert report.claim_outcome({"verdict": "too few runs"}) == "not yet run"
    best = {"verdict": "not significant", "candidate": "a", "best_mean": "b", "comparisons": []}
    assert report.claim_outcome(best) == "not reproduced"
    assert report.claim_outcome(True) == "reproduced"
    assert report.claim_outcome(False) == "not reproduced"


def test_flatten_claims_reads_tests_and_checks_at_any_depth():
    claims = {
        "n5": [{"claim": "a > b", "verdict": "supported", "mean_difference": 1.0,
                "se_difference": 0.1, "p_value": 0.001, "n_runs": 10}],
        "ordering": {"exact": True, "sampled_share": 0.8},
    }  # fmt: skip
    flat = report.flatten_claims(claims)
    assert [(c.text, c.outcome) for c in flat] == [
        ("a > b", "reproduced"),
        ("ordering.exact", "reproduced"),
    ]
    assert flat[0].path == "n5" and flat[0].p_value == 0.001


def test_the_check_passes_on_current_results_and_finds_stale_ones(results, tmp_path):
    checks = {c.name: c for c in report.check_results(results)}
    assert {n: c.status for n, c in checks.items()} == {"fig1_8": "ok", "fig4_2": "ok"}
    # the protocol moves on: the stored run no longer is its experiment's defaults
    stale = tmp_path / "stale"
    runner.run_experiment("fig1_8", out_dir=stale / "fig1_8", progress=False,
                          overrides={"episodes_per_state": 7})  # fmt: skip
    (stale / report.MANIFEST).write_text(json.dumps({"entries": {"fig1_8": {}}}))
    (check,) = report.check_results(stale)
    assert check.status == "stale" and "episodes_per_state: stored 7, protocol 50" in check.details
    assert cli.main(["report", "--results", str(stale), "--check"]) == 1
    # marked stale with a reason: reported, not a problem
    manifest = {"entries": {"fig1_8": {"stale": "rerun pending"}}}
    (stale / report.MANIFEST).write_text(json.dumps(manifest))
    (check,) = report.check_results(stale)
    assert check.status == "marked stale" and not check.problem and "rerun pending" in check.details
    assert cli.main(["report", "--results", str(stale), "--check"]) == 0


def test_a_quick_run_is_stale(tmp_path):
    runner.run_experiment("fig1_8", out_dir=tmp_path / "fig1_8", quick=True, progress=False)
    (check,) = report.check_results(tmp_path)
    assert check.problem and "--quick" in check.details


def test_the_report_page(results, tmp_path, capsys):
    out = tmp_path / "page"
    assert cli.main(["report", "--results", str(results), "--out", str(out)]) == 0
    assert str(out / "index.html") in capsys.readouterr().out
    page = (out / "index.html").read_text()
    md = (out / "index.md").read_text()
    # every experiment in book order, the stored ones with their figures copied beside
    positions = [page.find(f'id="{name}"') for name in ("fig1_8", "fig4_2", "fig7_4", "fig10_9")]
    assert -1 not in positions and positions == sorted(positions)
    assert (out / "figures" / "fig1_8" / "fig1_8.png").is_file()
    assert 'src="figures/fig1_8/fig1_8.png"' in page and "](figures/fig1_8/fig1_8.png)" in md
    assert "<script" not in page and "http" not in page.replace("http-equiv", "")
    # runs done against the book's, commit, CPU per run, the pending reason
    assert "1 done of 1 asked; the book: 1" in page and "commit abc1234" in page
    assert "2.5 s" in page and "500 runs at ~34 CPU s each" in page
    assert "partial (3 of 50 runs)" in page and "interim" in page
    assert "statrl run fig4_2 --out results/fig4_2 --set n_folds=4" in page
    assert (out / "figures" / "fig4_2" / "fig4_2.png").is_file()  # drawn from the 3 trials
    # the top table counts the claims of the partial run apart
    fig4_2 = report.load_entries(results)[1]
    assert fig4_2.interim and report.entry_claims(fig4_2)
    sections = _report_page.build_sections(report.load_entries(results),
                                           report.read_manifest(results))  # fmt: skip
    tally = _report_page.count_outcomes(sections)
    assert sum(tally["claims"].values()) == 0  # fig1_8 states no tested claim
    assert sum(tally["interim"].values()) == len(report.entry_claims(fig4_2))
    assert "claims of partial runs (interim)" in page and "| claims of partial runs" in md


def test_report_usage_errors(tmp_path, capsys):
    assert cli.main(["report", "--results", str(tmp_path / "none"), "--out", str(tmp_path)]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_the_page_names_the_documented_variant_or_the_books_setting(results, tmp_path):
    report.build_report(results, tmp_path / "page")
    md = (tmp_path / "page" / "index.md").read_text()
    assert "repeats bit for bit on the same CPU kernels" in md  # and in distribution elsewhere
    fig4_7 = md[md.index('<a id="fig4_7"></a>') : md.index('<a id="fig4_11"></a>')]
    assert "**documented variant**" in fig4_7
    assert "statrl run fig4_7 --set temperature=inverse --out results/fig4_7_inverse" in fig4_7
    assert "(not stored yet)" in fig4_7
    sections = _report_page.build_sections(report.load_entries(results),
                                           report.read_manifest(results))  # fmt: skip
    page = _report_page.Page({}, sections, {}, {}, {})
    (fact,) = page._variant_facts("fig10_9", {"target_window": "60", "n_trials": "2"})
    assert fact[0] == "the book's setting" and "statrl run fig10_9 --out results/fig10_9" in fact[1]
    assert page._variant_facts("fig1_8", {}) == []  # no documented variant: nothing
