"""The documented variants: each names a registered experiment and Config fields that exist,
`statrl run` says after a run which setting ran and names the other, and the stored results
of a variant carry its overrides."""

from __future__ import annotations

import json
import pathlib

import pytest
from statrl_drake.experiments import variants

from statrl_drake import cli, configs, experiments, report

RESULTS = pathlib.Path(__file__).resolve().parent.parent / "results"


@pytest.mark.parametrize("variant", variants.VARIANTS, ids=lambda v: v.entry)
def test_a_variant_sets_fields_of_its_experiments_config(variant):
    assert variant.experiment in experiments.EXPERIMENTS
    module = experiments.load(variant.experiment)
    config = configs.apply_overrides(module.Config(), {**variant.set, **variant.extra})
    assert config != module.Config(), "a variant must change the book's protocol"
    assert variant.entry != variant.experiment and variant.entry.startswith(variant.experiment)


def test_the_entry_names_are_unique():
    entries = [v.entry for v in variants.VARIANTS]
    assert len(entries) == len(set(entries))


def test_matching_compares_numbers_by_value_and_ignores_other_overrides():
    assert variants.matching_variant("fig10_9", {"target_window": 60.0}).entry == "fig10_9_window60"
    assert variants.matching_variant("fig10_9", {"target_window": "60", "n_trials": "2"})
    assert variants.matching_variant("fig10_9", {"target_window": "5"}) is None
    assert variants.matching_variant("fig10_9", {}) is None
    assert variants.matching_variant("fig4_2", {"temperature": "inverse"}) is None
    scaled = {"mean_scale": "0.10", "sigma": "1e-2", "methods": "niw,piw"}
    assert variants.matching_variant("fig8_5", scaled).entry == "fig8_5_scaled"


def test_closing_lines_name_what_ran_and_the_other_setting():
    book = "\n".join(variants.closing_lines("fig4_7", {}))
    assert "ran the book's printed setting" in book
    assert "statrl run fig4_7 --set temperature=inverse" in book
    assert "results/fig4_7_inverse" in book
    variant = "\n".join(variants.closing_lines("fig4_7", {"temperature": "inverse"}))
    assert "ran the documented variant fig4_7_inverse" in variant
    assert "statrl run fig4_7 " in variant and "results/fig4_7)" in variant
    assert variants.closing_lines("fig4_2", {}) == []
    assert all(len(line) <= 92 for line in book.splitlines())


def test_statrl_run_prints_the_closing_lines(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["run", "fig4_4", "--quick", "--no-progress", "--out", str(out)]
    assert cli.main([*argv, "--set", "temperature=inverse"]) == 0
    printed = capsys.readouterr().out
    assert "fig4_4 ran the documented variant fig4_4_inverse" in printed
    assert "statrl run fig4_4    (stored: results/fig4_4)" in printed


def test_a_stored_variant_carries_its_overrides():
    manifest = report.read_manifest(RESULTS)
    by_entry = {v.entry: v for v in variants.VARIANTS}
    for name, entry in manifest["entries"].items():
        if name in by_entry:
            variant = by_entry[name]
            assert entry["experiment"] == variant.experiment, name
            assert variants.matching_variant(variant.experiment, entry.get("set") or {}), name
            stored = json.loads((RESULTS / name / "config.json").read_text())
            assert variants.matching_variant(variant.experiment, stored.get("config", stored)), name
