"""A wheel (non-editable install) carries models/ and systems/, and what every run needs."""

from __future__ import annotations

import fnmatch
import os
import pathlib
import subprocess
import sys
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
tomllib = pytest.importorskip("tomllib")


def _setuptools_config() -> tuple[dict, dict]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return project["project"], project["tool"]["setuptools"]


def _shipped(path: pathlib.Path, include: list[str], package_data: dict) -> bool:
    """Whether setuptools' find + package-data of pyproject.toml put ``path`` in a wheel."""
    relative = path.relative_to(ROOT)
    package = ".".join(relative.parent.parts)
    for name in (package, *(package.rsplit(".", k)[0] for k in range(1, package.count(".") + 1))):
        if not any(fnmatch.fnmatch(name, pattern) for pattern in include):
            continue
        inside = relative.relative_to(pathlib.Path(*name.split("."))).as_posix()
        if any(fnmatch.fnmatch(inside, glob) for glob in package_data.get(name, [])):
            return True
    return False


@pytest.mark.parametrize("folder", ["models", "systems"])
def test_pyproject_ships_every_model_and_scenario_file(folder):
    _, setuptools = _setuptools_config()
    include = setuptools["packages"]["find"]["include"]
    package_data = setuptools["package-data"]
    files = [p for p in (ROOT / folder).rglob("*") if p.is_file()]
    assert files
    missing = [str(p.relative_to(ROOT)) for p in files if not _shipped(p, include, package_data)]
    assert missing == []


def test_matplotlib_is_a_core_dependency():
    project, _ = _setuptools_config()
    assert any(dep.startswith("matplotlib") for dep in project["dependencies"])


def test_a_wheel_install_finds_the_scenarios_and_runs_experiments(tmp_path):
    """Build the wheel, install it into a folder, make a task and run two experiments (one
    on Drake) from outside the source tree (about 20 s)."""
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(ROOT)],
        check=True,
        timeout=600,
    )
    (wheel,) = tmp_path.glob("*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "models/urdf/package.xml" in names and "systems/cartpole.yaml" in names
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
        "import experiments;"
        f"assert experiments.__file__.startswith({str(target)!r}), experiments.__file__;"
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
