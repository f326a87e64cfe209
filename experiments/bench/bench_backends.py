"""What the runner's backends cost: start-up and per-trial overhead of serial, process, Ray.

Run as ``python -m statrl_drake.experiments.bench.bench_backends [--trials N] [--sleep S]``.
Every trial is the same near no-op (``sleep`` seconds, a few normal draws), so the numbers
are the backends' own cost:

- start-up: the wall time of a run of ``2`` trials (a process pool: spawning its two workers
  and importing this module in them; Ray: ``ray.init`` of a local 2-CPU cluster on
  127.0.0.1, then the first tasks, which start the Ray workers);
- per trial: ``(wall(N trials) - wall(2 trials)) / (N - 2)`` (for the pool both runs pay
  its start-up, which varies by a few tenths of a second: hence the default ``N = 1000``),
  minus the trial's own ``sleep`` divided by the two workers (serial: not divided).

Prints one line per backend. Ray is skipped if it is not installed.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass

import numpy as np

from statrl_drake import runner
from statrl_drake.backends import ProcessBackend, RayBackend, SerialBackend


@dataclass
class Config:
    """The no-op trial's settings."""

    sleep: float = 0.0


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Sleep, draw three normals."""
    time.sleep(config.sleep)
    return {"draws": np.random.default_rng(seed).normal(size=3)}


def _wall(backend, config: Config, n: int) -> float:
    # The workers import the trial by its module's name, never __main__'s.
    from statrl_drake.experiments.bench import bench_backends

    seeds = runner.trial_seeds(0, n)
    start = time.perf_counter()
    runner.run_trials(bench_backends.run_trial, config, seeds, backend=backend, progress=False)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000, help="trials of the long run")
    parser.add_argument("--sleep", type=float, default=0.0, help="seconds each trial sleeps")
    args = parser.parse_args()
    from statrl_drake.experiments.bench.bench_backends import Config as PicklableConfig

    config, n = PicklableConfig(args.sleep), args.trials
    print(f"{n} trials of {args.sleep} s; load average {os.getloadavg()[0]:.1f}")

    serial = SerialBackend()
    start_serial = _wall(serial, config, 2)
    per_serial = (_wall(serial, config, n) - start_serial) / (n - 2) - args.sleep
    print(f"serial   start-up {start_serial:6.2f} s   per trial {1e3 * per_serial:7.2f} ms")

    pool = ProcessBackend(2)
    start_pool = _wall(pool, config, 2)
    per_pool = (_wall(pool, config, n) - start_pool) / (n - 2) - args.sleep / 2
    print(
        f"process  start-up {start_pool:6.2f} s   per trial {1e3 * per_pool:7.2f} ms "
        "(a new pool per run: start-up is paid by every run)"
    )

    try:
        import ray  # noqa: F401
    except ImportError:
        print("ray      not installed")
        return
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray_backend = RayBackend(init_options={"num_cpus": 2, "log_to_driver": False})
    begin = time.perf_counter()
    with ray_backend.session():
        init = time.perf_counter() - begin
        first = _wall(ray_backend, config, 2)
        warm2 = _wall(ray_backend, config, 2)
        per_ray = (_wall(ray_backend, config, n) - warm2) / (n - 2) - args.sleep / 2
        stop = time.perf_counter()
    shutdown = time.perf_counter() - stop
    print(
        f"ray      start-up {init + first:6.2f} s   per trial {1e3 * per_ray:7.2f} ms "
        f"(ray.init {init:.2f} s, first 2 trials {first:.2f} s, a warm run of 2 "
        f"{warm2:.2f} s, shutdown {shutdown:.2f} s)"
    )


if __name__ == "__main__":
    main()
