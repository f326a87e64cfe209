"""Cost of the Khepera task of §3.3.2 and of its graph.

Run ``python -m statrl_drake.experiments.bench.bench_khepera`` (``--quick`` for a smaller
version). Prints wall and CPU times of:

- the infrared sensors (eight sphere-traced rays on SceneGraph's signed-distance query) per
  call, in open space, beside a wall and along random walks, and one whole move (drive,
  the two collision queries, the sensors);
- episodes per second of 100 random moves, and the 20,000 training moves of the book's
  protocol (200 series of 100; target: well under a minute);
- training the 24 x 29 SOM (``minisom``) on those 20,000 x 8 samples and building the graph;
- Dijkstra from 100 centres on the SOM graph (the GGK's shortest paths), and the GGK and OGK
  features on every sample.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from statrl_drake.experiments import _khepera

from statrl_drake.drake.khepera import KheperaNavigation
from statrl_drake.features import GaussianKernel
from statrl_drake.features.graph import GeodesicGaussianKernel, graph_centers
from statrl_drake.policies import UniformPolicy


def timed(fn, repeats: int = 1):
    """``(result, best wall s, best CPU s)`` over ``repeats`` calls."""
    walls, cpus, out = [], [], None
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return out, min(walls), min(cpus)


def bench_sensors(task: KheperaNavigation, n: int) -> None:
    rng = np.random.default_rng(0)
    half = task.arena.size[0] / 2
    cases = {
        "open space": np.array([0.0, 0.0, 0.3]),
        "facing a wall": np.array([half - task.robot.body_radius - 0.01, 0.0, 0.0]),
    }
    for name, pose in cases.items():
        _, wall, cpu = timed(lambda p=pose: [task.sense(p, rng) for _ in range(n)])
        print(f"  sensors, {name:14s}: {1e6 * wall / n:7.1f} us wall, {1e6 * cpu / n:7.1f} us CPU")
    poses = [task.sample_start(rng) for _ in range(n)]
    _, wall, cpu = timed(lambda: [task.sense(p, rng) for p in poses])
    print(f"  sensors, random poses : {1e6 * wall / n:7.1f} us wall, {1e6 * cpu / n:7.1f} us CPU")
    _, wall, cpu = timed(lambda: [task.step(p, int(rng.integers(4)), rng) for p in poses])
    print(f"  drive + collision     : {1e6 * wall / n:7.1f} us wall, {1e6 * cpu / n:7.1f} us CPU")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    config = _khepera.KheperaConfig()
    if args.quick:
        config = _khepera.KheperaConfig(n_series=20, som_shape=(8, 9))
    n_moves = config.n_series * config.series_length
    task = _khepera.task(config.train_scenario)
    print(f"Khepera (training arena), {time.strftime('%Y-%m-%d %H:%M')}")
    bench_sensors(task, 200 if args.quick else 2000)

    rng = np.random.default_rng(1)
    _, wall, cpu = timed(lambda: task.rollout(UniformPolicy(4), 10, 100, rng), 2)
    print(f"  episodes of 100 random moves: {10 / wall:.1f}/s wall ({10 / cpu:.1f}/s CPU)")
    data, wall, cpu = timed(lambda: _khepera.collect(config, np.random.default_rng(2)))
    print(f"  {n_moves} training moves ({config.n_series} x {config.series_length}): "
          f"{wall:.2f} s wall, {cpu:.2f} s CPU")  # fmt: skip

    states = data.states.reshape(-1, data.state_dim)
    (som, som_s), wall, cpu = timed(lambda: _khepera.train_som(states, config, 0))
    print(f"  SOM {config.som_shape[0]} x {config.som_shape[1]} on {states.shape[0]} x "
          f"{states.shape[1]} samples ({config.som_epochs} epochs): {wall:.2f} s wall, "
          f"{cpu:.2f} s CPU")  # fmt: skip
    (graph, info), wall, cpu = timed(lambda: _khepera.som_graph(data, config, 0))
    print(f"  SOM + graph: {wall:.2f} s wall; {info['n_nodes']} nodes ({info['dead_units']} "
          f"dead units), {info['n_edges']} edges")  # fmt: skip

    centers = graph_centers(graph, min(100, graph.n_nodes), np.random.default_rng(3))
    _, wall, cpu = timed(lambda: graph.shortest_paths(centers), 5)
    print(f"  Dijkstra from {centers.size} centres: {1e3 * wall:.1f} ms wall")
    ggk = GeodesicGaussianKernel(graph, centers, 1000.0)
    ogk = GaussianKernel(graph.coordinates[centers], 1000.0)
    _, wall_g, _ = timed(lambda: ggk(states), 3)
    _, wall_o, _ = timed(lambda: ogk(states), 3)
    print(f"  features on {states.shape[0]} states, {centers.size} kernels: GGK (nearest "
          f"node + SP) {1e3 * wall_g:.1f} ms, OGK {1e3 * wall_o:.1f} ms")  # fmt: skip


if __name__ == "__main__":
    main()
