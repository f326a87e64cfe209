"""The documentation builds with warnings as errors, and its API reference lists every public
name of the package.

One build (the documented command, into a copy of ``docs/`` in a temporary directory, so the
generated pages and gallery outputs never touch the checkout) serves every test here: it runs
the gallery's examples, so an example that raises, a docstring Sphinx cannot parse or a broken
reference in a page fails it.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import pathlib
import pkgutil
import posixpath
import shutil
import subprocess
import sys

import pytest
from sphinx.util.inventory import InventoryFile

import statrl_drake

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# The docs' cross-reference extension: documented names resolve to objects as it finds them.
_spec = importlib.util.spec_from_file_location("_docs_aliases", DOCS / "_ext" / "aliases.py")
ALIASES = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ALIASES)
# What a build writes into the source tree: never copied, so the build starts clean.
GENERATED = {"_build", "api", "auto_examples", "_extra", "sg_execution_times.rst"}
SKIP_MODULES = ("statrl_drake.experiments",)  # scripts, mapped on the "Reproducing" page
OBJECT_ROLES = {"py:class", "py:exception", "py:function", "py:data"}


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    # A copy of docs/ beside links to the rest of the checkout, so that pages may include
    # files from it by relative path (scenario files, examples).
    checkout = tmp_path_factory.mktemp("checkout")
    for entry in ROOT.iterdir():
        if entry.name not in {"docs", ".git", ".venv"}:
            (checkout / entry.name).symlink_to(entry)
    source = checkout / "docs"
    shutil.copytree(
        DOCS,
        source,
        ignore=lambda folder, names: [
            n for n in names if pathlib.Path(folder) == DOCS and n in GENERATED
        ],
    )
    out = source / "_build" / "html"
    command = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html"]
    env = dict(os.environ, MPLBACKEND="Agg", RAY_USAGE_STATS_ENABLED="0")
    env.pop("RAY_ADDRESS", None)  # the Ray example starts its own local cluster
    done = subprocess.run(
        [*command, str(source), str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=1200,
    )
    assert done.returncode == 0, (
        f"sphinx exited {done.returncode}\n--- stdout (end)\n{done.stdout[-3000:]}"
        f"\n--- stderr (end)\n{done.stderr[-8000:]}"
    )
    return out


def test_the_pages_and_the_gallery_are_built(built: pathlib.Path) -> None:
    for page in ["index", "getting_started", "reproducing", "guide/index", "api/index"]:
        assert (built / f"{page}.html").is_file(), page
    guide = (DOCS / "guide" / "index.rst").read_text()
    for name in [line.strip() for line in guide.split(".. toctree::")[1].splitlines()[3:]]:
        if name:
            assert (built / "guide" / f"{name}.html").is_file(), name
    examples = sorted(p.stem for p in (DOCS / "examples").glob("plot_*.py"))
    assert examples, "the gallery has no examples"
    for name in examples:
        page = (built / "auto_examples" / f"{name}.html").read_text()
        shown = ("sphx-glr-single-img", "sphx-glr-multi-img", "meshcat-recording")
        assert any(mark in page for mark in shown), f"{name} shows no figure or recording"
    # The Drake example's Meshcat recording is copied beside the pages and embedded.
    cartpole = (built / "auto_examples" / "plot_03_cartpole_recording.html").read_text()
    assert '<iframe src="../recordings/cartpole_swingup.html"' in cartpole
    recording = built / "recordings" / "cartpole_swingup.html"
    assert recording.is_file() and recording.stat().st_size > 10_000


def _public_modules() -> list[str]:
    names = [statrl_drake.__name__]
    own = [str(pathlib.Path(statrl_drake.__file__).parent)]  # not the checkout on __path__
    for info in pkgutil.walk_packages(own, statrl_drake.__name__ + "."):
        private = any(part.startswith("_") for part in info.name.split("."))
        if not private and not info.name.startswith(SKIP_MODULES):
            names.append(info.name)
    return names


def test_every_public_name_is_in_the_api_reference(built: pathlib.Path) -> None:
    """Each name in each module's ``__all__`` is documented: under its own path, or (a
    re-export) as the same object under another public path."""
    with open(built / "objects.inv", "rb") as handle:
        inventory = InventoryFile.load(handle, "", posixpath.join)
    documented = {
        name for role, entries in inventory.items() if role in OBJECT_ROLES for name in entries
    }
    objects = {id(ALIASES.resolve(name)[1]) for name in documented}
    missing = []
    for module_name in _public_modules():
        module = importlib.import_module(module_name)
        for name in getattr(module, "__all__", ()):
            if f"{module_name}.{name}" in documented:
                continue
            if id(getattr(module, name)) not in objects:
                missing.append(f"{module_name}.{name}")
    assert not missing, f"not in the API reference: {missing}"
    assert len(documented) > 300, len(documented)  # the inventory was read at all
