"""Test-suite set-up: a task registered by the tests themselves (``_registered_task``), and
the ``toy`` experiment fixture."""

import importlib
import sys
from pathlib import Path

import pytest

from statrl_drake import experiments

TESTS_DIR = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS_DIR))

import _registered_task  # noqa: E402, F401  (registers test_pydrake_pendulum)


@pytest.fixture
def toy(monkeypatch: pytest.MonkeyPatch):
    """The toy experiment (``tests/_toy_experiment.py``) registered as ``toy`` for one test,
    with no failing seeds asked for; returns its module. A test module's own ``toy``
    fixture takes precedence."""
    monkeypatch.syspath_prepend(str(TESTS_DIR))
    monkeypatch.delenv("STATRL_TOY_FAIL_SEEDS", raising=False)
    monkeypatch.setattr(experiments, "_EXTRA", {})
    experiments.register("toy", "_toy_experiment")
    return importlib.import_module("_toy_experiment")
