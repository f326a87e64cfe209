"""A Drake task defined outside the package, as a user would add one: registered here (from
``conftest.py``), it is in ``TASKS`` and goes through every test that covers the registered
tasks (scenario, Gymnasium, recording, the reward on observations, M-PGPE and CEM) without
those tests naming it."""

from pathlib import Path

from statrl_drake.drake.registry import ScenarioTask, register_task

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"


@register_task("test_pydrake_pendulum")
class TestPydrakePendulum(ScenarioTask):
    """pydrake's own example pendulum, from ``examples/scenarios/pydrake_pendulum.yaml``."""

    __test__ = False  # not a pytest test class
    scenario_name = str(EXAMPLES / "pydrake_pendulum.yaml")
