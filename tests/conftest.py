"""Test-suite set-up: a task registered by the tests themselves (``_registered_task``)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _registered_task  # noqa: E402, F401  (registers test_pydrake_pendulum)
