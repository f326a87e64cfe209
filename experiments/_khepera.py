"""Shared protocol of the Khepera experiments, book §3.3.2 (figs. 3.10-3.17).

Per run (:func:`khepera_trial`):

1. **Samples.** 200 series of 100 uniformly random moves in the training arena
   (:class:`~statrl_drake.drake.khepera.KheperaNavigation`, ``systems/khepera_train.yaml``),
   each from a random free pose: 20,000 transitions of 8 sensor values.
2. **Graph.** A self-organising map (``minisom``) of ``24 x 29 = 696`` nodes on a
   rectangular grid (the book's size, about ``5 sqrt(n)`` for ``n = 20,000``; Vesanto et
   al.'s rule) trained on every sampled state; an edge joins the nodes of the two ends of
   every observed transition, weighted by the Euclidean distance of the nodes
   (:meth:`~statrl_drake.features.graph.StateGraph.from_transitions`). Map units that no
   sample is nearest to are not states and are dropped; if the rest is not connected, its
   largest component is kept (states of dropped nodes reach it through their nearest kept
   node) provided it holds ``min_component_fraction`` of the nodes, else
   :class:`~statrl_drake.features.graph.GraphNotConnectedError` says why.
3. **Bases.** ``k`` centres drawn uniformly from the nodes (nested: the first ``k`` of one
   draw), width ``sigma = 1000`` (sensor units). GGK: the off-node form
   ``exp(-(ED(s, s~) + SP(s~, c))^2 / (2 sigma^2))`` of §3.3.2, copied over the four actions
   (eq. 3.1; the book does not shift the kernels because the transitions are so noisy).
   OGK: ``exp(-||s - c||^2 / (2 sigma^2))`` on the raw 8-D sensor space at the same centres,
   copied likewise.
4. **LSPI** on the fixed samples (``estimator``, Bellman residual by default as in ch. 2),
   greedy improvement, at most ``max_iterations`` rounds.
5. **Test.** In the test arena (``systems/khepera_test.yaml``) from its fixed start, 150 moves
   of the greedy policy, stopped at the first collision; the *exploration* is the sum of the
   rewards of those moves (+1 per forward move, and the -2 of the collision that ended it,
   if any: the book's "sum of rewards"), averaged over ``n_tests = 5`` tests (the
   transitions are noisy, so the tests differ).

The book gives neither its SOM's training schedule nor the kernel counts on fig. 3.13's
axis; ours are config fields (``som_*``, ``n_kernels``).
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from statrl_drake.experiments.stats import save_figure

from statrl_drake.features import GaussianKernel, StateActionCopy
from statrl_drake.features.graph import (
    GeodesicGaussianKernel,
    GraphNotConnectedError,
    StateGraph,
    graph_centers,
)
from statrl_drake.policies import UniformPolicy
from statrl_drake.value import IllConditionedWarning, policy_iteration

METHODS = ("ggk", "ogk")
METHOD_LABELS = {"ggk": "Geodesic Gaussian kernels", "ogk": "Ordinary Gaussian kernels"}
PROJECTION = np.array(
    [[-1, -1, 0, 0, 1, 1, 0, 0], [0, 0, 1, 1, 0, 0, -1, -1]], dtype=float
)  # the book's 2 x 8 matrix of fig. 3.10(b): left/right (horizontal), front/back (vertical)
ACTION_SYMBOLS = {0: "^", 1: "v", 2: "<", 3: ">"}
"""Matplotlib markers for forward, backward, left and right rotation (the book's arrows)."""
BOOK = {"n_nodes": 696, "som_shape": [24, 29], "sigma": 1000.0, "n_tests": 5, "test_steps": 150}


@dataclass
class KheperaConfig:
    """Settings of the Khepera experiments (defaults: the book's protocol where it has one)."""

    n_trials: int = 30
    """Independent runs (fig. 3.13: 30)."""
    n_series: int = 200
    series_length: int = 100
    som_shape: tuple[int, int] = (24, 29)
    """SOM grid (the book: 24 x 29 = 696 nodes)."""
    som_sigma: float = 4.0
    """Initial neighbourhood radius of the SOM, in grid units (decays as 1 / (1 + 2t/T))."""
    som_learning_rate: float = 0.5
    som_epochs: int = 2
    """Passes over the samples, in random order."""
    min_component_fraction: float = 0.9
    n_kernels: tuple[int, ...] = (10, 20, 40, 60, 80, 100)
    sigma: float = 1000.0
    """Kernel width in sensor units (the book: 1000)."""
    estimator: str = "bellman_residual"
    max_iterations: int = 10
    n_tests: int = 5
    test_steps: int = 150
    methods: tuple[str, ...] = METHODS
    train_scenario: str = "khepera_train"
    test_scenario: str = "khepera_test"

    def quick(self) -> KheperaConfig:
        return dataclasses.replace(
            self,
            n_trials=1,
            n_series=20,
            series_length=50,
            som_shape=(6, 7),
            som_epochs=1,
            n_kernels=(10,),
            max_iterations=2,
            n_tests=1,
            test_steps=30,
        )


_TASKS: dict = {}


def task(name: str):
    """The task of a scenario, built once per process."""
    if name not in _TASKS:
        from statrl_drake.drake.khepera import KheperaNavigation

        _TASKS[name] = KheperaNavigation(name)
    return _TASKS[name]


# ------------------------------------------------------------------ samples and graph
def collect(config: KheperaConfig, rng: np.random.Generator):
    """The random-move samples in the training arena -> Episodes."""
    return task(config.train_scenario).rollout(
        UniformPolicy(4), config.n_series, config.series_length, rng
    )


def train_som(states: np.ndarray, config: KheperaConfig, seed: int):
    """A ``minisom.MiniSom`` trained on ``states (n, 8)``; returns ``(som, seconds)``."""
    from minisom import MiniSom

    x = np.asarray(states, dtype=float)
    rows, cols = (int(v) for v in config.som_shape)
    if rows < 1 or cols < 1 or rows * cols < 2:
        raise ValueError(f"som_shape must have at least 2 nodes, got {config.som_shape}")
    start = time.perf_counter()
    som = MiniSom(
        rows,
        cols,
        x.shape[1],
        sigma=float(config.som_sigma),
        learning_rate=float(config.som_learning_rate),
        neighborhood_function="gaussian",
        topology="rectangular",
        random_seed=int(seed),
    )
    som.random_weights_init(x)
    som.train(x, int(config.som_epochs), random_order=True, use_epochs=True)
    return som, time.perf_counter() - start


def som_graph(episodes, config: KheperaConfig, seed: int) -> tuple[StateGraph, dict]:
    """The SOM graph of the samples (see the module docstring) and facts about it."""
    tr = episodes.transitions()
    states = episodes.states.reshape(-1, episodes.state_dim)
    som, som_seconds = train_som(states, config, seed)
    nodes = som.get_weights().reshape(-1, states.shape[1])
    used = np.unique(cKDTree(nodes).query(states)[1])
    graph = StateGraph.from_transitions(
        tr.states, tr.next_states, tr.actions, 4,
        weights="euclidean", nodes=nodes[used], require_connected=False,
    )  # fmt: skip
    n_components, labels = graph.components()
    kept = graph.largest_component()
    if kept.n_nodes < config.min_component_fraction * graph.n_nodes:
        sizes = np.sort(np.bincount(labels))[::-1][:5].tolist()
        raise GraphNotConnectedError(
            f"the SOM graph's {graph.n_nodes} visited nodes fall into {n_components} "
            f"components (largest sizes {sizes}); the largest holds less than "
            f"{config.min_component_fraction:.0%}: collect more or longer series of moves, "
            "or use a smaller map"
        )
    info = {
        "som_nodes": int(nodes.shape[0]),
        "dead_units": int(nodes.shape[0] - used.size),
        "dropped_nodes": int(graph.n_nodes - kept.n_nodes),
        "n_nodes": kept.n_nodes,
        "n_edges": kept.n_edges,
        "som_seconds": float(som_seconds),
    }
    return kept, info


# ------------------------------------------------------------------ bases and learning
def bases(graph: StateGraph, centers: np.ndarray, sigma: float) -> dict:
    """GGK (off-node form) and OGK at the same centres, each copied over 4 actions."""
    ggk = GeodesicGaussianKernel(graph, centers, sigma, off_node="nearest")
    ogk = GaussianKernel(graph.coordinates[centers], sigma)
    return {"ggk": StateActionCopy(ggk, 4), "ogk": StateActionCopy(ogk, 4)}


def fit(config: KheperaConfig, data, features, gamma: float):
    with warnings.catch_warnings():
        # Wide kernels (sigma = 1000 on a 0..1023 scale) are nearly collinear; the guarded
        # solver regularises the solve and says so, here once per fit is enough.
        warnings.simplefilter("ignore", IllConditionedWarning)
        return policy_iteration(
            features,
            gamma,
            episodes=data,
            estimator=config.estimator,
            max_iterations=config.max_iterations,
        )


def explore(config: KheperaConfig, policy, rng: np.random.Generator) -> dict:
    """The test protocol: ``n_tests`` runs of ``test_steps`` from the test arena's start."""
    t = task(config.test_scenario)
    out = {"exploration": [], "forward_moves": [], "collided": []}
    for child in rng.spawn(int(config.n_tests)):
        run = t.run(policy, config.test_steps, child, start=t.start_pose, stop_on_collision=True)
        out["exploration"].append(float(run["rewards"].sum()))
        out["forward_moves"].append(int((run["rewards"] > 0).sum()))
        out["collided"].append(bool(run["collided"].any()))
    return out


def prepare(config: KheperaConfig, seed: int):
    """Samples, graph and the nested centre draw of one run."""
    data_rng, som_rng, center_rng, test_rng = np.random.default_rng(seed).spawn(4)
    start = time.perf_counter()
    data = collect(config, data_rng)
    collect_seconds = time.perf_counter() - start
    graph, info = som_graph(data, config, int(som_rng.integers(2**31)))
    info["collect_seconds"] = collect_seconds
    all_centers = graph_centers(graph, min(max(config.n_kernels), graph.n_nodes), center_rng)
    return data, graph, info, all_centers, test_rng


def khepera_trial(config: KheperaConfig, seed: int, progress=None) -> dict:
    """One run: for every kernel count, GGK and OGK policies, their tests and their cost."""
    data, graph, info, all_centers, test_rng = prepare(config, seed)
    gamma = task(config.train_scenario).gamma
    out: dict = {
        **info,
        "exploration": {m: [] for m in config.methods},
        "forward_moves": {m: [] for m in config.methods},
        "collision_rate": {m: [] for m in config.methods},
        "seconds": {m: [] for m in config.methods},
        "n_iterations": {m: [] for m in config.methods},
    }
    total, done = len(config.n_kernels) * len(config.methods), 0
    test_rngs = test_rng.spawn(len(config.n_kernels))
    for k, rng_k in zip(config.n_kernels, test_rngs, strict=True):
        centers = all_centers[: min(int(k), all_centers.size)]
        for method, rng_m in zip(config.methods, rng_k.spawn(len(config.methods)), strict=True):
            start = time.perf_counter()
            features = bases(graph, centers, config.sigma)[method]
            result = fit(config, data, features, gamma)
            out["seconds"][method].append(time.perf_counter() - start)
            test = explore(config, result.policy, rng_m)
            out["exploration"][method].append(float(np.mean(test["exploration"])))
            out["forward_moves"][method].append(float(np.mean(test["forward_moves"])))
            out["collision_rate"][method].append(float(np.mean(test["collided"])))
            out["n_iterations"][method].append(int(result.n_iterations))
            done += 1
            if progress is not None:
                progress(done, total)
    return out


def learn_policies(config: KheperaConfig, seed: int, n_kernels: int) -> dict:
    """One run's graph and its GGK and OGK greedy policies with ``n_kernels`` kernels."""
    data, graph, info, all_centers, test_rng = prepare(
        dataclasses.replace(config, n_kernels=(int(n_kernels),)), seed
    )
    gamma = task(config.train_scenario).gamma
    feats = bases(graph, all_centers[: int(n_kernels)], config.sigma)
    policies = {m: fit(config, data, feats[m], gamma).policy for m in config.methods}
    return {"data": data, "graph": graph, "info": info, "centers": all_centers,
            "policies": policies, "rng": test_rng}  # fmt: skip


# ------------------------------------------------------------------ plotting helpers
def save(fig, path) -> list:
    return [save_figure(fig, path, dpi=110)]


def draw_arena(ax, scenario) -> None:
    """The arena's walls and obstacles as a floor plan (metres)."""
    from matplotlib.patches import Circle, Polygon, Rectangle

    a = scenario.plant.arena
    lx, ly, t = a.size[0], a.size[1], a.wall_thickness
    ax.add_patch(Rectangle((-lx / 2 - t, -ly / 2 - t), lx + 2 * t, ly + 2 * t, color="0.45"))
    ax.add_patch(Rectangle((-lx / 2, -ly / 2), lx, ly, color="white"))
    for ob in a.obstacles:
        if ob.shape == "cylinder":
            ax.add_patch(Circle(ob.center, ob.size[0], color="0.25"))
            continue
        c, s = np.cos(np.radians(ob.yaw_deg)), np.sin(np.radians(ob.yaw_deg))
        hx, hy = ob.size[0] / 2, ob.size[1] / 2
        corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        pts = corners @ np.array([[c, s], [-s, c]]) + np.asarray(ob.center)
        ax.add_patch(Polygon(pts, color="0.25"))
    ax.set_xlim(-lx / 2 - t, lx / 2 + t)
    ax.set_ylim(-ly / 2 - t, ly / 2 + t)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
