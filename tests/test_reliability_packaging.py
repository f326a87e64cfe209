"""A wheel (non-editable install) carries everything inside the statrl_drake namespace:
the package, its experiments (statrl_drake.experiments), models/ and systems/."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
tomllib = pytest.importorskip("tomllib")


def _setuptools_config() -> tuple[dict, dict]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return project["project"], project["tool"]["setuptools"]


def _source_dir(package: str, package_dir: dict) -> pathlib.Path:
    """Where setuptools takes ``package`` from (the longest mapped prefix wins)."""
    for prefix in sorted(package_dir, key=len, reverse=True):
        if package == prefix or package.startswith(prefix + "."):
            rest = package[len(prefix) + 1 :].split(".") if package != prefix else []
            return ROOT / package_dir[prefix] / pathlib.Path(*rest)
    return ROOT / pathlib.Path(*package.split("."))


def test_every_python_package_of_the_tree_is_installed_inside_statrl_drake():
    _, setuptools = _setuptools_config()
    packages, package_dir = setuptools["packages"], setuptools["package-dir"]
    assert all(p == "statrl_drake" or p.startswith("statrl_drake.") for p in packages)
    listed = {_source_dir(p, package_dir).resolve() for p in packages}
    for top in ("statrl_drake", "experiments"):
        for init in (ROOT / top).rglob("__init__.py"):
            assert init.parent.resolve() in listed, f"{init.parent} is not installed"
    for folder in ("models", "systems"):
        assert (ROOT / folder).resolve() in listed


def test_matplotlib_is_a_core_dependency():
    project, _ = _setuptools_config()
    assert any(dep.startswith("matplotlib") for dep in project["dependencies"])


def test_a_wheel_install_finds_the_scenarios_and_runs_experiments(tmp_path):
    """Build the wheel, install it into a folder, make a task and run two experiments (one
    on Drake) from outside the source tree (about 20 s)."""
    # Build from a copy without build/ and *.egg-info: setuptools reuses build/lib, so a
    # checkout that built a wheel before would ship that build's stale files.
    source = tmp_path / "source"
    shutil.copytree(
        ROOT,
        source,
        ignore=shutil.ignore_patterns(
            ".git", ".venv", "build", "dist", "runs", "*.egg-info", "__pycache__"
        ),
    )
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(source)],
        check=True,
        timeout=600,
    )
    (wheel,) = tmp_path.glob("*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for folder in ("models", "systems"):
        for path in (ROOT / folder).rglob("*"):
            if path.is_file():
                assert f"statrl_drake/{path.relative_to(ROOT).as_posix()}" in names
    assert "statrl_drake/experiments/fig10_9.py" in names
    tops = {n.split("/")[0] for n in names if "/" in n and ".dist-info" not in n}
    assert tops == {"statrl_drake"}, tops
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), wheel],
        check=True,
        timeout=600,
    )
    code = (
        "import statrl_drake, numpy as np; from statrl_drake.drake import make_env;"
        "from statrl_drake.policies import UniformPolicy;"
        f"assert statrl_drake.__file__.startswith({str(target)!r}), statrl_drake.__file__;"
        "import statrl_drake.experiments as ex;"
        f"assert ex.__file__.startswith({str(target)!r}), ex.__file__;"
        "make_env('cartpole').rollout(UniformPolicy(3), 1, 3, np.random.default_rng(0));"
        "make_env('humanoid_2dof')"
    )
    env = dict(os.environ, PYTHONPATH=str(target), MPLBACKEND="Agg")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path, env=env, timeout=300)
    for name in ("fig1_8", "fig9_6"):
        out = tmp_path / "runs" / name
        cli = [sys.executable, "-m", "statrl_drake.cli", "run", name, "--quick", "--no-progress"]
        subprocess.run([*cli, "--out", str(out)], check=True, cwd=tmp_path, env=env, timeout=300)
        assert (out / "summary.json").is_file()
