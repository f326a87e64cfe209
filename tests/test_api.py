"""The public API of ``statrl_drake``: lazy exports, and a runnable example for each."""

from __future__ import annotations

import doctest
import inspect
import subprocess
import sys

import pytest

import statrl_drake

HEAVY = ("scipy", "pydrake", "matplotlib", "statrl_drake.policies", "statrl_drake.density")


def test_importing_the_package_loads_none_of_the_heavy_modules():
    code = (
        "import sys, statrl_drake; "
        f"print([m for m in {HEAVY!r} if m in sys.modules]); "
        "print(statrl_drake.Episodes.__name__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:2] == ["[]", "Episodes"]


@pytest.mark.parametrize("name", statrl_drake.__all__)
def test_every_exported_name_resolves_to_its_module_object(name):
    value = getattr(statrl_drake, name)
    assert name in dir(statrl_drake)
    assert getattr(value, "__name__", name) == name


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        statrl_drake.nothing_here  # noqa: B018


def test_the_api_covers_what_the_readme_uses():
    for name in ("Episodes", "make_env", "GibbsPolicy", "reinforce", "pgpe", "m_pgpe", "LSCDE",
                 "ModelEnv", "load_run", "save", "load", "GaussianPrior"):  # fmt: skip
        assert name in statrl_drake.__all__


def _examples(name: str) -> list[doctest.DocTest]:
    """The doctests of an exported object: its own docstring's, else the package's
    ``__test__`` entry for it."""
    obj = getattr(statrl_drake, name)
    finder = doctest.DocTestFinder(recurse=False)
    tests = [t for t in finder.find(obj, name, module=inspect.getmodule(obj)) if t.examples]
    if not tests and name in statrl_drake.__test__:
        text = statrl_drake.__test__[name]
        globs = dict(vars(statrl_drake))
        tests = [doctest.DocTestParser().get_doctest(text, globs, name, None, 0)]
    return tests


@pytest.mark.parametrize("name", statrl_drake.__all__)
def test_every_exported_object_has_an_example_that_runs(name):
    tests = _examples(name)
    assert tests, f"statrl_drake.{name} has no docstring example"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in tests:
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0 and result.attempted > 0


def test_the_package_docstring_example_runs():
    result = doctest.testmod(statrl_drake, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 0
