"""The hand-ordered registry of experiments cannot drift from the folder: every module of
``experiments/`` that defines a ``run_trial`` is registered, and every registered name has
its module. (The order stays by hand: it is the book's, which ``statrl list`` and the
report follow.)"""

from __future__ import annotations

import ast
import pathlib

from statrl_drake import experiments

FOLDER = pathlib.Path(experiments.__file__).resolve().parent


def _defines_run_trial(path: pathlib.Path) -> bool:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return any(
        isinstance(node, ast.FunctionDef | ast.Assign) and "run_trial" in _names(node)
        for node in tree.body
    )


def _names(node: ast.AST) -> set[str]:
    if isinstance(node, ast.FunctionDef):
        return {node.name}
    targets = []
    for target in getattr(node, "targets", []):  # ``a = ...`` and ``a, b = ...``
        targets += target.elts if isinstance(target, ast.Tuple) else [target]
    return {t.id for t in targets if isinstance(t, ast.Name)}


def test_every_experiment_module_is_registered_and_every_name_has_a_module():
    modules = {p.stem for p in FOLDER.glob("*.py") if not p.stem.startswith("_")}
    protocol = {name for name in modules if _defines_run_trial(FOLDER / f"{name}.py")}
    assert protocol, f"no experiment modules found in {FOLDER}"
    unregistered = sorted(protocol - set(experiments.EXPERIMENTS))
    assert not unregistered, (
        f"experiments/ modules with a run_trial not in EXPERIMENTS: {unregistered}"
    )
    missing = sorted(set(experiments.EXPERIMENTS) - modules)
    assert not missing, f"EXPERIMENTS names without a module in {FOLDER}: {missing}"
    without = sorted(set(experiments.EXPERIMENTS) & modules - protocol)
    assert not without, f"registered modules that define no run_trial: {without}"
    assert len(set(experiments.EXPERIMENTS)) == len(experiments.EXPERIMENTS), "a name twice"


def test_every_benchmark_script_is_in_the_benchmarks_readme():
    bench = FOLDER / "bench"
    listed = (bench / "README.md").read_text(encoding="utf-8")
    scripts = sorted(p.name for p in bench.glob("*.py") if not p.stem.startswith("_"))
    missing = [name for name in scripts if f"`{name}`" not in listed]
    assert not missing, f"experiments/bench/README.md does not describe: {missing}"
