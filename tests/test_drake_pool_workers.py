"""RolloutPool workers die with their parent; SimulationDiverged is the engine's error."""

from __future__ import annotations

import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from _helpers import kill_group


def test_the_package_exports_the_engine_simulation_diverged():
    from statrl_drake import drake
    from statrl_drake.drake import env, systems

    assert drake.SimulationDiverged is env.SimulationDiverged
    assert issubclass(drake.SimulationDiverged, systems.SimulationDiverged)
    assert issubclass(drake.SimulationDiverged, drake.RolloutError)


_POOL_PARENT = textwrap.dedent(
    """
    import time
    import numpy as np
    from statrl_drake.drake import RolloutPool
    from statrl_drake.envs.classic import BookPendulum
    from statrl_drake.policies import GibbsPolicy

    if __name__ == "__main__":  # spawned workers import this file
        pool = RolloutPool("cartpole", n_workers=2)
        policy = GibbsPolicy(BookPendulum().book_features())
        pool.rollout(policy, 2, 2, np.random.default_rng(0))
        print(" ".join(str(pid) for pid in pool._executor._processes), flush=True)
        time.sleep(120)
    """
)


def _alive(pid: int) -> bool:
    try:
        status = pathlib.Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "\nState:\tZ" not in status  # a zombie has exited


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_rollout_pool_workers_die_when_their_parent_is_killed(tmp_path):
    script = tmp_path / "pool_parent.py"
    script.write_text(_POOL_PARENT)
    parent = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, start_new_session=True
    )
    try:
        line = parent.stdout.readline().decode()
        workers = [int(pid) for pid in line.split()]
        assert len(workers) == 2 and all(_alive(pid) for pid in workers), line
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 15
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(pid) for pid in workers), "a worker outlived its parent"
    finally:
        kill_group(parent)
