"""Episodes of one task simulated by worker processes: :class:`RolloutPool`.

Each worker builds the task's env once (a name of :data:`~statrl_drake.drake.tasks.TASKS`
gets its class, whose rewards may need more than a plain :class:`DrakeEnv` computes) and
simulates its share of the episodes from seeds drawn in the calling process, so a pool
returns exactly the serial :meth:`DrakeEnv.rollout` result.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os

import numpy as np

from statrl_drake.data import Episodes
from statrl_drake.drake.env import DrakeEnv, SeededRollout
from statrl_drake.drake.tasks import TASKS
from statrl_drake.rollout import FixedSamples, Sampler, check_count

__all__ = ["RolloutPool"]

_WORKER_ENV: DrakeEnv | None = None


def _worker_init(source: str, parent_pid: int) -> None:
    global _WORKER_ENV
    from statrl_drake.runner import die_with_parent

    die_with_parent(parent_pid)  # a killed parent leaves no worker behind

    _WORKER_ENV = TASKS[source]() if source in TASKS else DrakeEnv(source)


def _worker_rollout(policy, seeds, horizon, param_sampler, state_sampler=None, states=None):
    assert _WORKER_ENV is not None
    episodes, _ = _WORKER_ENV.rollout_seeded(
        policy,
        seeds,
        horizon,
        param_sampler=param_sampler,
        initial_state_sampler=state_sampler,
        initial_states=states,
    )
    return episodes


def _share(sampler, size: int):
    """The part of ``sampler`` one worker's ``size`` episodes use: a
    :class:`~statrl_drake.rollout.FixedSamples` hands its next ``size`` rows to that worker
    (a copy of the whole list in every worker would restart at its first row); any other
    sampler draws from each episode's own generator and is shipped as it is."""
    if isinstance(sampler, FixedSamples):
        return FixedSamples(sampler.sample(size, None))
    return sampler


class RolloutPool(SeededRollout):
    """Episodes simulated by worker processes, each holding its own built diagram.

    ``pool.rollout(policy, n, T, rng)`` returns exactly what ``DrakeEnv(source).rollout``
    returns for the same generator state (the seeds are drawn here and split across the
    workers). Use as a context manager, or call :meth:`close`. The workers die with the
    process that made the pool, however it ends (:func:`statrl_drake.runner.die_with_parent`).

    Parameters
    ----------
    source:
        Scenario file path or task name (each worker loads it; a name of
        :data:`statrl_drake.drake.tasks.TASKS` builds that task's class).
    n_workers:
        Number of processes.
    start_method:
        multiprocessing start method; ``spawn`` (the default) never forks a process that
        holds Drake or Meshcat threads.
    """

    def __init__(self, source: str | os.PathLike, n_workers: int = 2, start_method: str = "spawn"):
        self.source = str(source)
        self.n_workers = check_count("n_workers", n_workers)
        context = multiprocessing.get_context(start_method)
        self._executor = concurrent.futures.ProcessPoolExecutor(
            self.n_workers,
            mp_context=context,
            initializer=_worker_init,
            initargs=(self.source, os.getpid()),
        )

    def episodes_of_seeds(
        self,
        policy,
        seeds: np.ndarray,
        horizon: int | None,
        *,
        param_sampler: Sampler | None = None,
        initial_state_sampler: Sampler | None = None,
        initial_states: np.ndarray | None = None,
    ) -> Episodes:
        """:meth:`DrakeEnv.rollout_seeded <statrl_drake.drake.env.DrakeEnv.rollout_seeded>`
        over the workers, each simulating a share of the seeds: the same episodes."""
        n = seeds.size
        if initial_states is not None:
            initial_states = np.asarray(initial_states, dtype=float)
            if initial_states.ndim != 2 or initial_states.shape[0] != n:
                raise ValueError(
                    f"initial_states has shape {initial_states.shape}, expected ({n}, nx)"
                )
        chunks = [c for c in np.array_split(np.arange(n), self.n_workers) if c.size]
        futures = [
            self._executor.submit(
                _worker_rollout,
                policy,
                seeds[c],
                horizon,
                _share(param_sampler, c.size),
                _share(initial_state_sampler, c.size),
                None if initial_states is None else initial_states[c],
            )
            for c in chunks
        ]
        return Episodes.concatenate([f.result() for f in futures])

    def close(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> RolloutPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
