"""Write the API reference's pages from the package's ``__all__`` lists.

Run by ``conf.py`` before Sphinx reads anything, so the reference follows the code: each
module's ``__all__`` is its public API. Every module gets one page: its docstring, an
autosummary table of its names, then each name's full entry (``autoclass`` with its members,
``autofunction``, ...). An object is documented once, under its shortest public path
(``statrl_drake.features.GaussianKernel``, not also under ``statrl_drake.features.base``);
the other modules that export it link there, and the top-level shortcuts
(``statrl_drake.LSCDE``) are a table of such links.

A module this file does not place in an area still gets a page, under "Other modules", so a
new module is never left out of the reference.
"""

from __future__ import annotations

import importlib
import inspect
import pathlib
import pkgutil
from types import ModuleType

PACKAGE = "statrl_drake"
SKIP = ("statrl_drake.experiments",)  # scripts, one per book figure: see reproducing.rst

# (title, blurb, top-level entries); each entry covers a module and everything below it.
AREAS: list[tuple[str, str, list[str]]] = [
    (
        "Samples",
        "The one sample container, the batched rollout loop and importance weights.",
        ["statrl_drake.data", "statrl_drake.rollout", "statrl_drake.importance"],
    ),
    (
        "Environments",
        "Tasks in numpy with exact ground truth, and the book's robots as Drake diagrams.",
        ["statrl_drake.envs", "statrl_drake.drake"],
    ),
    (
        "Features and policies",
        "Basis functions over states (and actions) and the policies built on them.",
        ["statrl_drake.features", "statrl_drake.policies"],
    ),
    (
        "Learners",
        "Part II (value-based), Part III (policy search), Part IV (transition models), "
        "planning, and the sumi-e agent.",
        [
            "statrl_drake.value",
            "statrl_drake.search",
            "statrl_drake.density",
            "statrl_drake.reduction",
            "statrl_drake.model_based",
            "statrl_drake.planning",
            "statrl_drake.sumie",
        ],
    ),
    (
        "Experiments and files",
        "Running trials, the backends they run on, finished runs, the command line, files.",
        [
            "statrl_drake.runner",
            "statrl_drake.protocol",
            "statrl_drake.seeds",
            "statrl_drake.records",
            "statrl_drake.rundir",
            "statrl_drake.backends",
            "statrl_drake.lifetime",
            "statrl_drake.machine",
            "statrl_drake.runs",
            "statrl_drake.report",
            "statrl_drake.claims",
            "statrl_drake.cli",
            "statrl_drake.io",
        ],
    ),
]

KINDS = ("Classes", "Functions", "Constants and registries", "Exceptions and warnings")
ENTRIES = {
    "Classes": ".. autoclass:: {name}\n   :members:\n   :show-inheritance:\n",
    "Exceptions and warnings": ".. autoexception:: {name}\n   :show-inheritance:\n",
    "Functions": ".. autofunction:: {name}\n",
    "Constants and registries": ".. autodata:: {name}\n",
}


def public_modules() -> list[str]:
    """Every module of the package that the reference covers, in import order."""
    package = importlib.import_module(PACKAGE)
    names = [PACKAGE]
    # The package's own folder only: a source checkout on sys.path also puts the checkout
    # root on ``__path__`` (for experiments/), and walking that would find the package again.
    own = [str(pathlib.Path(package.__file__).parent)]
    for info in pkgutil.walk_packages(own, PACKAGE + "."):
        parts = info.name.split(".")
        if any(part.startswith("_") for part in parts) or info.name.startswith(SKIP):
            continue
        names.append(info.name)
    return names


def public_names(module: ModuleType) -> list[str]:
    """The module's ``__all__`` (a package without one exports nothing of its own)."""
    return list(getattr(module, "__all__", ()))


def _kind(obj: object) -> str:
    if inspect.isclass(obj):
        return "Exceptions and warnings" if issubclass(obj, BaseException) else "Classes"
    if callable(obj):
        return "Functions"
    return "Constants and registries"


def _title(text: str, char: str) -> str:
    return f"{text}\n{char * len(text)}\n"


def _summary(text: str | None) -> str:
    first = (text or "").strip().split("\n\n")[0]
    return " ".join(first.split())


class Reference:
    """Which public path documents each object: the first module (shortest path) that exports
    it, packages before the modules inside them."""

    def __init__(self, modules: list[str]) -> None:
        self.modules = {name: importlib.import_module(name) for name in modules}
        self.home: dict[int, str] = {}  # id(object) -> "module.name"
        order = sorted(modules, key=lambda name: (name.count("."), modules.index(name)))
        for module_name in order:
            if module_name == PACKAGE:
                continue  # the shortcuts are documented where they live
            module = self.modules[module_name]
            for name in public_names(module):
                self.home.setdefault(id(getattr(module, name)), f"{module_name}.{name}")

    def children(self, module_name: str) -> list[str]:
        depth = module_name.count(".") + 1
        return [
            name
            for name in self.modules
            if name.startswith(module_name + ".") and name.count(".") == depth
        ]

    def page(self, module_name: str) -> str:
        """A module's page: its docstring, a summary table, an entry per name documented
        here, links to the names documented under a shorter path, its submodules."""
        module = self.modules[module_name]
        names = public_names(module)
        objects = {name: getattr(module, name) for name in names}
        here = [n for n in names if self.home[id(objects[n])] == f"{module_name}.{n}"]
        elsewhere = [n for n in names if n not in here]
        lines = [_title(module_name, "="), f".. automodule:: {module_name}"]
        if module_name in self.home.values():  # search.pgpe: a function and its module
            lines.append("   :no-index:")
        lines += ["", f".. currentmodule:: {module_name}", ""]
        if here:
            lines += [".. autosummary::", "   :nosignatures:", ""]
            lines += [f"   {name}" for name in here]
            lines.append("")
        if elsewhere:
            links = ", ".join(f":obj:`{n} <{self.home[id(objects[n])]}>`" for n in elsewhere)
            lines += [f"Also exported here: {links}.", ""]
        children = self.children(module_name)
        if children:
            lines += [_title("Modules", "-")]
            for child in children:
                summary = _summary(self.modules[child].__doc__)
                lines.append(f"- :doc:`{child}`" + (f": {summary}" if summary else ""))
            lines += ["", ".. toctree::", "   :hidden:", ""]
            lines += [f"   {child}" for child in children]
            lines.append("")
        for kind in KINDS:
            of_kind = [name for name in here if _kind(objects[name]) == kind]
            if of_kind:
                lines.append(_title(kind, "-"))
                lines += [ENTRIES[kind].format(name=name) for name in of_kind]
        return "\n".join(lines)

    def shortcuts(self) -> str:
        """The names ``import statrl_drake`` gives, each linked to its page."""
        package = self.modules[PACKAGE]
        lines = [
            _title("Top-level names", "="),
            ".. module:: statrl_drake",
            "   :no-index:",
            "",
            "The names importable from the package itself (``import statrl_drake as srl``;",
            "each loads its subpackage on first use). Each is documented where it lives:",
            "",
            ".. list-table::",
            "   :header-rows: 1",
            "   :widths: 30 70",
            "",
            "   * - ``statrl_drake.``",
            "     - documented as",
        ]
        for name in public_names(package):
            home = self.home[id(getattr(package, name))]
            lines += [f"   * - ``{name}``", f"     - :obj:`{home}`"]
        return "\n".join(lines) + "\n"


def write_api_pages(out_dir: pathlib.Path) -> list[str]:
    """Write ``out_dir/index.rst``, the shortcuts and one page per module; return the pages."""
    modules = public_modules()
    reference = Reference(modules)
    placed = [top for _, _, tops in AREAS for top in tops]
    covered = {m for m in modules for top in placed if m == top or m.startswith(top + ".")}
    # A new top-level module gets its own entry; anything below it is on its pages.
    others = [m for m in modules if m not in covered and m != PACKAGE and m.count(".") == 1]
    areas = AREAS + ([("Other modules", "Not yet placed in an area.", others)] if others else [])

    pages = {"shortcuts": reference.shortcuts()}
    pages.update({name: reference.page(name) for name in modules if name != PACKAGE})
    index = [
        ".. _api:",
        "",
        _title("API reference", "="),
        "Every public name of every module: what each module's ``__all__`` lists, with its",
        "docstring. Each object is documented once, under the shortest path it is exported",
        "from; the other modules that export it link there. The names importable from",
        "``statrl_drake`` itself (``statrl_drake.LSCDE``, ...) are listed in",
        ":doc:`shortcuts`.",
        "",
        ".. toctree::",
        "   :hidden:",
        "",
        "   shortcuts",
    ]
    index += [f"   {top}" for _, _, tops in areas for top in tops]
    index.append("")
    for title, blurb, tops in areas:
        index += [_title(title, "-"), blurb, ""]
        for top in tops:
            summary = _summary(reference.modules[top].__doc__)
            index.append(f"- :doc:`{top}`" + (f": {summary}" if summary else ""))
        index.append("")
    pages["index"] = "\n".join(index)

    out_dir.mkdir(parents=True, exist_ok=True)
    files = {out_dir / f"{name}.rst": text for name, text in pages.items()}
    for path, text in files.items():
        if not path.exists() or path.read_text() != text:  # unchanged pages stay unchanged
            path.write_text(text)
    for path in out_dir.glob("*.rst"):  # a module that went away leaves the reference
        if path not in files:
            path.unlink()
    return list(pages)
