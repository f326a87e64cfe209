"""Helpers several test modules share (``tests/`` is on ``sys.path``, see ``conftest.py``)."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
from collections.abc import Callable

import numpy as np

from statrl_drake import runner
from statrl_drake.policies import DiscretePolicy


def run_quietly(module, out_dir, config=None, **kwargs) -> runner.RunResult:
    """``runner.run_experiment`` of ``module`` into ``out_dir`` without progress bars."""
    return runner.run_experiment(module, config, out_dir=out_dir, progress=False, **kwargs)


def file_lines(path: pathlib.Path) -> list[str]:
    """The lines of the text file ``path``; none if it does not exist (yet)."""
    return path.read_text().splitlines() if path.exists() else []


def check_every_flipped_byte(
    saved: pathlib.Path,
    damaged: pathlib.Path,
    load: Callable[[pathlib.Path], object],
    error: type[Exception],
    check_loaded: Callable[[object, int], None],
    one_line: bool = False,
) -> None:
    """Flip each byte of the file ``saved`` in turn (written to ``damaged``) and load it.

    Each load raises ``error`` naming the damaged file (in one line if ``one_line``), or
    returns what ``check_loaded(loaded, offset)`` accepts: a byte the archive does not check
    (a timestamp, a comment, padding) may change nothing. More than half the bytes must raise.
    """
    raw = saved.read_bytes()
    raised = 0
    for offset in range(len(raw)):
        flipped = bytearray(raw)
        flipped[offset] ^= 0xFF
        damaged.write_bytes(bytes(flipped))
        try:
            loaded = load(damaged)
        except error as caught:
            assert str(damaged) in str(caught)
            assert not one_line or "\n" not in str(caught)
            raised += 1
        else:
            check_loaded(loaded, offset)
    assert raised > len(raw) // 2


class OneParameterPolicy(DiscretePolicy):
    """A test policy with one parameter ``params[0]``, held as a float; subclasses say what
    it means in ``probabilities``."""

    n_params = 1

    def __init__(self, value: float = 0.0) -> None:
        self._p = np.array([float(value)])

    @property
    def params(self):
        return self._p.copy()

    @params.setter
    def params(self, value):
        self._p = np.asarray(value, dtype=float).reshape(1)


def kill_group(process: subprocess.Popen) -> None:
    """SIGKILL what is still alive of the process group ``process`` leads (it was started
    with ``start_new_session=True``), and reap ``process``."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


def check_rollouts_follow_the_seed(
    env, policy, n_episodes: int, horizon: int, seed: int, actions_differ: bool = False
) -> None:
    """``env.rollout`` draws the same episodes from two generators seeded ``seed``, and other
    states (and, if ``actions_differ``, other actions) from one seeded ``seed + 1``."""
    a, b, c = (
        env.rollout(policy, n_episodes, horizon, np.random.default_rng(s))
        for s in (seed, seed, seed + 1)
    )
    for name in ("states", "actions", "rewards", "logp_behavior"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.allclose(a.states, c.states)
    assert not actions_differ or not np.array_equal(a.actions, c.actions)
