"""Every registered experiment runs with --quick and writes its summary and figures."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from statrl_drake import experiments
from statrl_drake.runner import run_experiment

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", experiments.EXPERIMENTS)
def test_quick_run_writes_summary_and_figures(name, tmp_path):
    result = run_experiment(name, quick=True, out_dir=tmp_path, progress=False)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["meta"]["experiment"] == name and summary["meta"]["quick"] is True
    assert result.figures and all(p.exists() and p.stat().st_size > 0 for p in result.figures)
    assert all(p.suffix == ".png" for p in result.figures)


def test_fig1_8_matches_the_closed_form(tmp_path):
    result = run_experiment("fig1_8", out_dir=tmp_path, progress=False)
    assert result.summary["max_abs_value_error"] < 1e-12


def test_ch2_summary_has_the_documented_keys(tmp_path):
    result = run_experiment("ch2_lspi", quick=True, out_dir=tmp_path, progress=False)
    for key in ("optimal_policy_rate", "q_mse"):
        assert set(result.summary[key]) == set(result.summary["methods"])
        for per_task in result.summary[key].values():
            assert all(len(v) == len(result.summary["n_episodes"]) for v in per_task.values())


def test_readme_examples_run(tmp_path):
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    assert blocks, "README has no python example"
    env = dict(os.environ, MPLBACKEND="Agg")
    for code in blocks:
        subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path, env=env, timeout=300)


def test_ci_script_finds_the_readme_commands():
    readme = (ROOT / "README.md").read_text().splitlines()
    for tag in ("# 1. setup", "# 3. the tests"):
        index = next(i for i, line in enumerate(readme) if line.startswith(tag))
        assert readme[index + 1].startswith(".venv/bin/") or readme[index + 1].startswith(
            "python3 -m venv"
        )
