"""Shared protocol of the chapter-3 experiments (basis design on graphs).

Grid world (§3.2, figs. 3.2-3.4): the two-room grid of
:func:`statrl_drake.envs.gridworld.two_room_grid`; a data set is 20 random walks of 500
steps from uniformly random start states (the uniform random policy); the graph is built
from it with unit edge weights. Four bases, 40 functions each, copied over the 4 actions
(160 basis functions):

- ``ggk``: geodesic Gaussian kernels (eq. 3.2), one centre at the goal and 39 drawn
  uniformly from the other nodes, extended over actions by the shifting scheme (eq. 3.3);
- ``ogk``: ordinary Gaussian kernels at the same centres and width, copied (eq. 3.1);
- ``gle``: the 40 smoothest graph-Laplacian eigenvectors (combinatorial Laplacian);
- ``dw``: the 40 most global diffusion wavelets (max level 10, tolerance 1e-10).

The text gives both "40 GGKs" and "one centre at the goal and the remaining 9": we use 40,
which agrees with its footnote (160 basis functions) and with the 40 GLEs and DWs. The
kernel width of fig. 3.3 is not given (sigma^2 = 30 is for the illustration of fig. 3.2);
``sigma = 5`` here (``sigma^2 = 25``), a config field. The goal is absorbing: all four
bases are zero there (:class:`~statrl_drake.features.graph.TerminalMask`; the shifting
scheme needs it, see :class:`~statrl_drake.features.graph.ShiftedStateActionFeatures`),
so its value is exactly the true 0.

LSPI is the book's (ch. 2): Bellman-residual evaluation (eq. 2.2) on the fixed data set,
greedy improvement, at most 20 rounds. Measured against the exact ``V*`` (value
iteration): the MSE of ``V-hat(s) = max_a Q-hat(s, a)`` over all 326 states, and the fraction
of states whose greedy action is optimal (ties allowed).
"""

from __future__ import annotations

import dataclasses
import pathlib
import warnings
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats

from statrl_drake.envs.gridworld import two_room_grid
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

GRID_METHODS = ("ggk", "ogk", "gle", "dw")
METHOD_LABELS = {
    "ggk": "Geodesic Gaussian kernels",
    "ogk": "Ordinary Gaussian kernels",
    "gle": "Graph-Laplacian eigenbases",
    "dw": "Diffusion wavelets",
}
BOOK_MSE = {"ggk": 1.03e-2, "ogk": 1.19e-2, "gle": 4.73e-4, "dw": 5.00e-4}


@dataclass
class GridConfig:
    """Settings of the grid-world experiments (defaults: the book's protocol)."""

    n_trials: int = 50
    """Independent data sets (the book shows one; we average over many)."""
    n_walks: int = 20
    """Random walks per data set."""
    walk_length: int = 500
    """Steps per random walk."""
    n_basis: int = 40
    """Basis functions per family (times 4 actions)."""
    sigma: float = 5.0
    """Width of the GGKs and OGKs."""
    dw_max_level: int = 10
    dw_tol: float = 1e-10
    estimator: str = "bellman_residual"
    """LSPI's evaluation: ``bellman_residual`` (eq. 2.2) or ``fixed_point`` (LSTD-Q)."""
    max_iterations: int = 20
    methods: tuple[str, ...] = GRID_METHODS

    def quick(self) -> GridConfig:
        return dataclasses.replace(self, n_trials=2, n_walks=10, walk_length=300, max_iterations=2)


def grid_bases(mdp, graph: StateGraph, n_basis: int, sigma: float, rng, config=None) -> dict:
    """The four action-extended bases of one data set, keyed by method."""
    goal = np.array([[float(mdp.goal)]])
    centers = graph_centers(graph, n_basis, rng, goals=goal)
    ggk = GeodesicGaussianKernel(graph, centers, sigma)
    ogk = GaussianKernel(graph.coordinates[centers], sigma, transform=mdp.coordinates_of)
    max_level = 10 if config is None else config.dw_max_level
    tol = 1e-10 if config is None else config.dw_tol
    return {
        "ggk": ShiftedStateActionFeatures(ggk, mdp.n_actions, terminal=goal),
        "ogk": StateActionCopy(TerminalMask(ogk, goal), mdp.n_actions),
        "gle": StateActionCopy(
            TerminalMask(GraphLaplacianEigenbasis(graph, n_basis), goal), mdp.n_actions
        ),
        "dw": StateActionCopy(
            TerminalMask(DiffusionWavelets(graph, n_basis, max_level, tol), goal), mdp.n_actions
        ),
        "_centers": centers,
        "_state_bases": {"ggk": ggk, "ogk": ogk},
    }


def grid_trial(config: GridConfig, seed: int, progress=None) -> dict:
    """One data set: every method's values, greedy actions, MSE and optimal fraction."""
    mdp = two_room_grid()
    rng = np.random.default_rng(seed)
    data = mdp.rollout(UniformPolicy(mdp.n_actions), config.n_walks, config.walk_length, rng)
    graph = StateGraph.from_episodes(data, transform=mdp.coordinates_of)
    bases = grid_bases(mdp, graph, config.n_basis, config.sigma, rng, config)
    v_star, _, _ = mdp.value_iteration()
    mask = mdp.optimal_action_mask()
    labels = mdp.state_labels[:, None]
    out: dict = {"n_nodes": graph.n_nodes, "n_edges": graph.n_edges, "methods": {}}
    for k, method in enumerate(config.methods):
        features = bases[method]
        with warnings.catch_warnings():
            # 160 kernels on 326 states are nearly collinear; the guarded solver regularises.
            warnings.simplefilter("ignore", IllConditionedWarning)
            result = policy_iteration(
                features,
                mdp.gamma,
                episodes=data,
                estimator=config.estimator,
                max_iterations=config.max_iterations,
            )
        q = features.q_values(labels, result.theta)
        greedy = result.policy.greedy_actions(labels)
        v = q[np.arange(mdp.n_states), greedy]
        out["methods"][method] = {
            "mse": float(np.mean((v - v_star) ** 2)),
            "optimal_fraction": float(np.mean(mask[np.arange(mdp.n_states), greedy])),
            "values": v.tolist(),
            "greedy": greedy.tolist(),
            "n_iterations": result.n_iterations,
        }
        if progress is not None:
            progress(k + 1, len(config.methods))
    return out


def grid_summary(config: GridConfig, trials: list[dict]) -> dict:
    per = {m: [t["methods"][m] for t in trials] for m in config.methods}
    mse = {m: float(np.mean([c["mse"] for c in cells])) for m, cells in per.items()}
    out = {
        "methods": list(config.methods),
        "n_data_sets": len(trials),
        "mse": mse,
        "mse_median": {m: float(np.median([c["mse"] for c in v])) for m, v in per.items()},
        "mse_se": {
            m: stats.mean_se([c["mse"] for c in v])[1] if len(v) > 1 else None
            for m, v in per.items()
        },
        "optimal_fraction": {
            m: float(np.mean([c["optimal_fraction"] for c in v])) for m, v in per.items()
        },
        "optimal_policy_rate": {
            m: float(np.mean([c["optimal_fraction"] == 1.0 for c in v])) for m, v in per.items()
        },
        "book_mse": {m: BOOK_MSE[m] for m in config.methods},
    }
    if "ggk" in per and "ogk" in per:
        frac = {m: [c["optimal_fraction"] for c in v] for m, v in per.items()}
        out["claims"] = [
            stats.paired(
                frac["ggk"],
                frac[m],
                f"GGK's greedy policy is optimal in more states than {m}",
                "ggk",
                m,
            )
            for m in config.methods
            if m != "ggk"
        ]
    return out


def grid_image(mdp, values: np.ndarray) -> np.ndarray:
    """A ``(rows, cols)`` image of per-state values, NaN on walls."""
    img = np.full(mdp.shape, np.nan)
    for k, (r, c) in enumerate(mdp.cells):
        img[r, c] = values[k]
    return img


def draw_walls(ax, mdp) -> None:
    from matplotlib.patches import Rectangle

    for r in range(mdp.shape[0]):
        for c in range(mdp.shape[1]):
            if mdp.label_at(r, c) is None:
                ax.add_patch(Rectangle((c + 0.5, r + 0.5), 1, 1, color="black"))
    gr, gc = mdp.cells[mdp.goal - 1]
    ax.add_patch(Rectangle((gc + 0.5, gr + 0.5), 1, 1, fill=False, edgecolor="red", lw=2))


def show_grid(ax, mdp, values, title, log=False, floor=1e-3, cmap="viridis"):
    v = np.asarray(values, dtype=float)
    if log:
        v = np.log10(np.maximum(v, floor))
    img = grid_image(mdp, v)
    extent = (0.5, mdp.shape[1] + 0.5, mdp.shape[0] + 0.5, 0.5)
    im = ax.imshow(img, extent=extent, cmap=cmap, interpolation="nearest")
    draw_walls(ax, mdp)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    return im


def save(fig, path: pathlib.Path) -> list:
    return [stats.save_figure(fig, path, dpi=110)]


def plot_kernel_curves(summary: dict, key: str, ylabel: str, title: str, path, ylim=None):
    """GGK's and OGK's ``summary[key][method]`` against the number of kernels, with the
    band of ``summary[key + "_se"]`` where there is one (Figures 3.7, 3.13 and 3.14)."""
    plt = stats.pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    k = summary["n_kernels"]
    for method, style in (("ggk", "o-"), ("ogk", "s--")):
        if method not in summary[key]:
            continue
        mean = np.asarray(summary[key][method])
        ax.plot(k, mean, style, label=METHOD_LABELS[method])
        se = summary.get(f"{key}_se", {}).get(method)
        if se is not None:
            ax.fill_between(k, mean - np.asarray(se), mean + np.asarray(se), alpha=0.2)
    ax.set_xlabel("number of kernels")
    ax.set_ylabel(ylabel)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title, fontsize=10)
    return save(fig, pathlib.Path(path))


# ------------------------------------------------------------------ the robot arm (§3.3.1)
ARM_METHODS = ("ggk", "ogk")


@dataclass
class ArmConfig:
    """Settings of the arm experiments (defaults: the book's protocol where it gives one).

    Data: ``n_series`` series of ``series_length`` random moves from random start states
    (the book: 50 x 1,000); the graph has unit edge weights; the first centres are the goal
    states, the rest drawn uniformly from the other nodes; GGKs use the shifting scheme
    (eq. 3.3), OGKs (same centres and width, in joint-angle grid steps) the copy (eq. 3.1).
    The kernel width is not in the book: ``sigma`` grid steps (one step is 5 degrees).
    Bellman-residual LSPI, greedy improvement. Success: the greedy policy brings the hand
    to the object within ``max_test_steps`` moves; ``success_rate`` is the fraction of
    non-goal start states from which it does (every start once, so it is exact for a
    uniformly random start).
    """

    n_trials: int = 30
    n_series: int = 50
    series_length: int = 1000
    n_kernels: tuple[int, ...] = (5, 10, 16, 20, 25, 30, 40)
    sigma: float = 20.0
    estimator: str = "bellman_residual"
    max_iterations: int = 10
    max_test_steps: int = 200
    methods: tuple[str, ...] = ARM_METHODS

    def quick(self) -> ArmConfig:
        return dataclasses.replace(
            self, n_trials=1, series_length=500, n_kernels=(10,), max_iterations=1
        )


_ARM = {}


def arm_task():
    """The arm task, built once per process (its collision tables take a few seconds)."""
    if "arm" not in _ARM:
        from statrl_drake.drake.arm import TwoJointArm

        _ARM["arm"] = TwoJointArm()
    return _ARM["arm"]


def arm_features(arm, graph, centers, sigma: float) -> dict:
    goals = arm.goal_states
    ggk = GeodesicGaussianKernel(graph, centers, sigma)
    ogk = GaussianKernel(graph.coordinates[centers], sigma, transform=arm.coordinates_of)
    return {
        "ggk": ShiftedStateActionFeatures(ggk, 4, terminal=goals),
        "ogk": StateActionCopy(TerminalMask(ogk, goals), 4),
    }


def arm_fit(config: ArmConfig, arm, data, features):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        return policy_iteration(
            features,
            arm.gamma,
            episodes=data,
            estimator=config.estimator,
            max_iterations=config.max_iterations,
        )


def arm_data(config: ArmConfig, seed: int):
    arm = arm_task()
    rng = np.random.default_rng(seed)
    data = arm.rollout(UniformPolicy(4), config.n_series, config.series_length, rng)
    # A series that starts beside a goal and enters it at once leaves a two-node island.
    graph = StateGraph.from_episodes(
        data, transform=arm.coordinates_of, require_connected=False
    ).largest_component()
    return arm, rng, data, graph


def arm_trial(config: ArmConfig, seed: int, progress=None, keep_values: bool = False) -> dict:
    """One run: for every kernel count, GGK and OGK policies and their success rates."""
    arm, rng, data, graph = arm_data(config, seed)
    centers_rng = np.random.default_rng(rng.integers(2**32))
    all_centers = graph_centers(
        graph, max(config.n_kernels), centers_rng, goals=arm.goal_states, missing_goals="skip"
    )
    states = arm.states_deg
    start_ok = np.ones(arm.n_states, dtype=bool)
    start_ok[arm.goal_indices] = False
    out: dict = {
        "n_nodes": graph.n_nodes,
        "n_edges": graph.n_edges,
        "n_states": arm.n_states,
        "n_goals": int(arm.goal_indices.size),
        "success_rate": {m: [] for m in config.methods},
        "reaches_from_start": {m: [] for m in config.methods},
    }
    total = len(config.n_kernels) * len(config.methods)
    done = 0
    for k in config.n_kernels:
        # Nested centre sets: the first k of one draw (goals first).
        feats = arm_features(arm, graph, all_centers[:k], config.sigma)
        for method in config.methods:
            result = arm_fit(config, arm, data, feats[method])
            greedy = result.policy.greedy_actions(states)
            steps = arm.greedy_paths(greedy, config.max_test_steps)
            out["success_rate"][method].append(float(np.mean(steps[start_ok] >= 0)))
            out["reaches_from_start"][method].append(bool(steps[arm.start] >= 0))
            if keep_values:
                q = feats[method].q_values(states, result.theta)
                out.setdefault("values", {})[method] = q.max(axis=1).tolist()
                out.setdefault("greedy", {})[method] = greedy.tolist()
            done += 1
            if progress is not None:
                progress(done, total)
    return out


def arm_image(arm, values: np.ndarray) -> np.ndarray:
    """``(elbow, shoulder)`` image of per-state values (NaN where no state), for imshow."""
    img = np.full(arm.grid_shape, np.nan)
    flat = arm._flat_index(arm.states_deg)
    img.flat[flat] = values
    return img.T


def arm_extent(arm) -> tuple[float, float, float, float]:
    h = arm.step_deg / 2
    return (arm.axes[0][0] - h, arm.axes[0][-1] + h, arm.axes[1][0] - h, arm.axes[1][-1] + h)


def show_arm(ax, arm, values, title, log=True, path=None, floor=1e-4):
    v = np.asarray(values, dtype=float)
    if log:
        v = np.log10(np.maximum(v, floor))
    im = ax.imshow(
        arm_image(arm, v), origin="lower", extent=arm_extent(arm), aspect="auto", cmap="viridis"
    )
    free = np.zeros(arm.n_states)
    mask = np.isnan(arm_image(arm, free))
    ax.imshow(
        np.where(mask, 1.0, np.nan), origin="lower", extent=arm_extent(arm), aspect="auto",
        cmap="gray_r", vmin=0, vmax=1,
    )  # fmt: skip
    g = arm.goal_states
    ax.plot(g[:, 0], g[:, 1], "s", mfc="none", mec="red", ms=4, label="goal (hand on object)")
    if path is not None:
        p = arm.states_deg[path]
        ax.plot(p[:, 0], p[:, 1], "-", color="white", lw=1.5)
        ax.plot(p[0, 0], p[0, 1], "o", color="white")
        ax.annotate("A", p[0], color="white", xytext=(4, 4), textcoords="offset points")
    ax.set_xlabel("shoulder angle theta1 [deg]")
    ax.set_ylabel("elbow angle theta2 [deg]")
    ax.set_title(title, fontsize=9)
    return im
