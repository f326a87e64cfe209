"""The package's modules import one another without cycles.

The import graph is read from the source: every ``import`` of a ``statrl_drake`` module, at
module level or inside a function (a function-level import is a dependency too), and inside
a module-level ``__getattr__`` (a lazy import, or a hook that keeps a moved name importable
from its old module, is one as well: such a hook is how a cycle hides from a graph that
skips it). A cycle is a strongly connected component of more than one module; there must be
none. Then every module is imported first in a fresh interpreter of its own group, so a
cycle that only shows at run time (a name used before its module finished) fails too.

``python tests/test_import_graph.py [ROOT]`` prints the graph's size and its cycles.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"statrl_drake": ROOT / "statrl_drake", "statrl_drake.experiments": ROOT / "experiments"}


def _modules(packages: dict[str, Path] = PACKAGES) -> dict[str, Path]:
    found = {}
    for prefix, folder in packages.items():
        for path in sorted(folder.rglob("*.py")):
            rel = path.relative_to(folder).with_suffix("")
            if "experiments" in rel.parts and prefix == "statrl_drake":
                continue  # a link to experiments/ in some trees
            parts = [p for p in rel.parts if p != "__init__"]
            found[".".join([prefix, *parts])] = path
    return found


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    deps = set()
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            # ``from pkg import module`` depends on the module, ``from module import name``
            # on the module.
            targets = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in modules]
            targets = targets or [base]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        for target in targets:
            if target.startswith("statrl_drake"):
                resolved = _resolve(target, modules)
                if resolved is not None and resolved != name:
                    deps.add(resolved)
    return deps


def import_graph(packages: dict[str, Path] = PACKAGES) -> dict[str, set[str]]:
    modules = _modules(packages)
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in graph:
                    continue
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def test_cycle_finder_finds_a_planted_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_sees_function_level_and_getattr_imports(tmp_path):
    names = ("x", "y", "z")
    modules = {f"statrl_drake.{n}": tmp_path / f"{n}.py" for n in names}
    modules["statrl_drake.x"].write_text(
        "def f():\n    from statrl_drake.y import g\n\n"
        "def __getattr__(name):\n    from statrl_drake.z import h\n"
    )
    deps = _imports("statrl_drake.x", modules["statrl_drake.x"], modules)
    assert deps == {"statrl_drake.y", "statrl_drake.z"}


def test_the_package_has_no_import_cycle():
    graph = import_graph()
    assert "statrl_drake.drake.env" in graph and graph["statrl_drake.drake.env"]
    assert "statrl_drake.value.iteration" in graph and graph["statrl_drake.value.iteration"]
    assert cycles(graph) == [], "import cycles"


def _private_uses(name: str, path: Path) -> list[str]:
    """``module._member`` names that ``name`` takes from another ``statrl_drake`` module:
    imported (``from m import _x``) or read from an imported module (``m._x``); private
    *modules* (``experiments._ch3``) are not members."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found, aliases = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("statrl_drake"):
            for alias in node.names:
                aliases.add(alias.asname or alias.name)
                private = alias.name.startswith("_") and not alias.name.startswith("__")
                if private and node.module != "statrl_drake.experiments":
                    found.append(f"{node.module}.{alias.name}")
        elif isinstance(node, ast.Import):
            aliases |= {a.asname or a.name.split(".")[0] for a in node.names
                        if a.name.startswith("statrl_drake")}  # fmt: skip
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in aliases and node.attr.startswith("_")
                and not node.attr.startswith("__")):  # fmt: skip
            found.append(f"{node.value.id}.{node.attr}")
    return found


def test_no_private_member_is_used_across_modules():
    # drake/ and density/ are checked by their own tests; bench scripts may time internals.
    skip = ("statrl_drake.drake", "statrl_drake.density", "statrl_drake.experiments.bench")
    uses = {
        name: found
        for name, path in _modules().items()
        if not name.startswith(skip) and (found := _private_uses(name, path))
    }
    assert uses == {}, uses


def test_private_uses_are_found(tmp_path):
    path = tmp_path / "m.py"
    path.write_text("from statrl_drake.a import _x, y\nfrom statrl_drake import b\nb._z\n")
    assert _private_uses("statrl_drake.m", path) == ["statrl_drake.a._x", "b._z"]


@pytest.mark.parametrize("half", [0, 1])
def test_every_module_imports_first_in_a_fresh_interpreter(half):
    # Each module first, in a fresh interpreter per half of the list (the modules imported
    # before a module are only the ones it imports itself).
    names = sorted(n for n in import_graph() if ".experiments" not in n)[half::2]
    script = (
        "import importlib, sys\n"
        f"for name in {names!r}:\n"
        "    for loaded in [m for m in sys.modules if m.startswith('statrl_drake')]:\n"
        "        del sys.modules[loaded]\n"
        "    importlib.import_module(name)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]


if __name__ == "__main__":
    root = Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else ROOT
    graph = import_graph({"statrl_drake": root / "statrl_drake",
                          "statrl_drake.experiments": root / "experiments"})  # fmt: skip
    found = cycles(graph)
    print(f"{root}: {len(graph)} modules, {sum(map(len, graph.values()))} import edges, "
          f"{len(found)} cycles")  # fmt: skip
    for component in found:
        print(f"  {len(component)} modules: {', '.join(component)}")
