"""Cost of the graph bases of ch. 3 on the two-room grid world and on the arm's graph.

Run ``python -m statrl_drake.experiments.bench.bench_graph`` (``--skip-arm`` for the grid
world only). Prints wall times (best of ``--repeats``) of:

- building the MDP-induced graph from the samples (20 x 500 on the grid, 50 x 1,000 on the
  arm);
- the GGK features: Dijkstra from every centre plus the shifted table (eq. 3.3), and their
  evaluation on every sample; the OGK features evaluated on every sample;
- the 40 smoothest graph-Laplacian eigenvectors and the 40 most global diffusion wavelets;
- one LSPI run (Bellman residual, greedy, the experiments' iteration cap) with the GGK and
  with the OGK features, and each feature construction's share of it.

The arm's task tables (Drake collision checks of every grid point and move) are timed too.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np

from statrl_drake.features import GaussianKernel, StateActionCopy
from statrl_drake.features.graph import (
    DiffusionWavelets,
    GeodesicGaussianKernel,
    GraphLaplacianEigenbasis,
    ShiftedStateActionFeatures,
    StateGraph,
    TerminalMask,
    graph_centers,
)
from statrl_drake.policies import UniformPolicy
from statrl_drake.value import IllConditionedWarning, policy_iteration


def best(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def bench_task(name, task, data, goals, n_centers, sigma, max_iterations, repeats) -> None:
    print(f"\n== {name}: {data.n_episodes} x {data.horizon} samples")
    t_graph, graph = best(
        lambda: StateGraph.from_episodes(data, transform=task.coordinates_of), repeats
    )
    print(f"graph: {graph.n_nodes} nodes, {graph.n_edges} edges, built in {t_graph:.3f} s")
    centers = graph_centers(graph, n_centers, np.random.default_rng(0), goals, "skip")
    states = data.states.reshape(-1, data.state_dim)

    def make_ggk():
        return ShiftedStateActionFeatures(
            GeodesicGaussianKernel(graph, centers, sigma), 4, terminal=goals
        )

    t_ggk, ggk = best(make_ggk, repeats)
    t_ggk_eval, _ = best(lambda: ggk.state_features(states), repeats)
    ogk = StateActionCopy(
        TerminalMask(GaussianKernel(graph.coordinates[centers], sigma, task.coordinates_of), goals),
        4,
    )
    t_ogk_eval, _ = best(lambda: ogk.state_features(states), repeats)
    print(f"GGK ({n_centers} centres): shortest paths + shifted table {t_ggk:.3f} s, "
          f"evaluation on {states.shape[0]} states {t_ggk_eval:.3f} s")  # fmt: skip
    print(f"OGK ({n_centers} centres): evaluation on {states.shape[0]} states {t_ogk_eval:.3f} s")
    t_gle, _ = best(lambda: GraphLaplacianEigenbasis(graph, 40), repeats)
    t_dw, dw = best(lambda: DiffusionWavelets(graph, 40), 1)
    print(f"GLE (40 smoothest): {t_gle:.3f} s; DW (40, max level 10, tol 1e-10): {t_dw:.3f} s "
          f"(dictionary {dw.dictionary_size_}, scaling sizes {dw.level_sizes_})")  # fmt: skip
    for label, feats, t_build in (
        ("GGK", ggk, t_ggk + t_ggk_eval),
        ("OGK", ogk, t_ogk_eval),
    ):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            t_pi, res = best(
                lambda f=feats: policy_iteration(
                    f, task.gamma, episodes=data, max_iterations=max_iterations
                ),
                1,
            )
        print(f"LSPI with {label}: {t_pi:.2f} s ({res.n_iterations} iterations); feature "
              f"construction + one evaluation = {100 * t_build / t_pi:.1f} % of it")  # fmt: skip


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-arm", action="store_true")
    args = parser.parse_args(argv)
    print(f"BLAS threads: OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'default')}")
    from statrl_drake.envs.gridworld import two_room_grid

    mdp = two_room_grid()
    data = mdp.rollout(UniformPolicy(4), 20, 500, np.random.default_rng(0))
    bench_task("two-room grid", mdp, data, np.array([[float(mdp.goal)]]), 40, 5.0, 20,
               args.repeats)  # fmt: skip
    if args.skip_arm:
        return
    from statrl_drake.drake.arm import TwoJointArm

    t = time.perf_counter()
    arm = TwoJointArm()
    print(f"\narm task tables (Drake collision checks): {time.perf_counter() - t:.2f} s, {arm}")
    data = arm.rollout(UniformPolicy(4), 50, 1000, np.random.default_rng(0))
    bench_task("two-joint arm", arm, data, arm.goal_states, 40, 20.0, 10, 1)


if __name__ == "__main__":
    main()
