"""Figure 3.12 (and 3.10(b)): the SOM graph and the action each policy takes at its nodes.

One run of the Khepera protocol (:mod:`statrl_drake.experiments._khepera`) with 100 kernels of
width 1000: the greedy action of the GGK and of the OGK policy at every node of the SOM graph,
drawn at the node's image under the book's 2 x 8 projection (horizontal: right minus left
sensors, vertical: front minus back), and, as in fig. 3.10(b), the graph itself with its
edges of weight below 250 (the strong, short ones).

``summary["action_fractions"]`` gives, per method, the fraction of nodes choosing each
action, and ``facing_obstacle_actions`` the same over the nodes whose two front sensors both
read at least ``facing_threshold`` (the book's pose "C", facing a wall), where the book finds
OGK backing away and GGK turning. As an extra, ``cv_sigmas`` selects each method's width by
5-fold cross-validation of the first policy evaluation (:func:`statrl_drake.value.cross_validate`,
held-out Bellman residual) and reports the chosen width and its test exploration.

Measured (one run, root seed 0, ``statrl run fig3_12``, 80 s): 640 nodes (56 of the 696 map
units unvisited), 5,676 edges; the graph has the book's shape (a dense hub at "all sensors
0" with arms for obstacles left, right, ahead and behind). The policies agree on 93% of the
nodes: forward 75% / 74% (GGK / OGK), backward 21% / 25%, rotations 4% / 1%; GGK turns away
from obstacles at the sides (left rotation with the right sensors high, right rotation with
the left ones), OGK hardly turns. At the 18 nodes facing an obstacle both back away (the
book: GGK turns there). Test exploration GGK 95.2, OGK 82.8; the CV chose widths 2000 (GGK)
and 1000 (OGK), exploring 81.8 and 93.4.
"""

from __future__ import annotations

import dataclasses
import pathlib
import warnings

import numpy as np
from statrl_drake.experiments import _khepera, stats

NAME = "fig3_12"
REPRODUCES = "Figure 3.12: Khepera actions at the SOM nodes, GGK vs OGK (100 kernels)"


@dataclasses.dataclass
class Config(_khepera.KheperaConfig):
    n_trials: int = 1
    n_kernels: tuple[int, ...] = (100,)
    edge_threshold: float = 250.0
    """Edges lighter than this are drawn (fig. 3.10(b))."""
    facing_threshold: float = 500.0
    cv_sigmas: tuple[float, ...] = (250.0, 500.0, 1000.0, 2000.0)
    """Candidate widths of the extra CV (empty: no CV)."""

    def quick(self) -> Config:
        return dataclasses.replace(super().quick(), n_kernels=(10,), cv_sigmas=(500.0, 1000.0))


def _cv_sigma(config: Config, run: dict, method: str) -> float:
    from statrl_drake.policies import GibbsPolicy
    from statrl_drake.value import IllConditionedWarning, cross_validate

    centers = run["centers"][: config.n_kernels[0]]

    def factory(sigma: float):
        return _khepera.bases(run["graph"], centers, sigma)[method]

    start = factory(config.sigma)
    policy = GibbsPolicy(start, np.zeros(start.n_features), tau=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        cv = cross_validate(run["data"], factory, policy, 0.9, config.cv_sigmas, [0.0],
                            config.estimator, "none", 5, rng=np.random.default_rng(0))  # fmt: skip
    return float(cv.best_sigma)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    k = int(config.n_kernels[0])
    run = _khepera.learn_policies(config, seed, k)
    graph = run["graph"]
    nodes = graph.coordinates
    out = {
        **run["info"],
        "nodes": nodes.tolist(),
        "edges": np.array(graph.adjacency.nonzero()).T.tolist(),
        "edge_weights": np.asarray(graph.adjacency[graph.adjacency.nonzero()]).ravel().tolist(),
        "greedy": {m: p.greedy_actions(nodes).tolist() for m, p in run["policies"].items()},
        "exploration": {},
    }
    test_rngs = run["rng"].spawn(len(config.methods) * 2)
    for i, (m, policy) in enumerate(run["policies"].items()):
        out["exploration"][m] = _khepera.explore(config, policy, test_rngs[i])["exploration"]
    if config.cv_sigmas:
        out["cv_sigma"], out["cv_exploration"] = {}, {}
        for i, m in enumerate(config.methods):
            sigma = _cv_sigma(config, run, m)
            feats = _khepera.bases(graph, run["centers"][:k], sigma)[m]
            policy = _khepera.fit(config, run["data"], feats, 0.9).policy
            rng = test_rngs[len(config.methods) + i]
            out["cv_sigma"][m] = sigma
            out["cv_exploration"][m] = _khepera.explore(config, policy, rng)["exploration"]
            if progress is not None:
                progress(i + 1, len(config.methods))
    return out


def _fractions(actions: np.ndarray) -> list[float]:
    if actions.size == 0:
        return [0.0] * 4
    return (np.bincount(actions, minlength=4) / actions.size).tolist()


def summarize(config: Config, trials: list[dict]) -> dict:
    from statrl_drake.drake.khepera import ACTION_NAMES

    t = trials[0]
    nodes = np.asarray(t["nodes"])
    facing = np.minimum(nodes[:, 2], nodes[:, 3]) >= config.facing_threshold
    greedy = {m: np.asarray(a, dtype=int) for m, a in t["greedy"].items()}
    out = {
        "actions": list(ACTION_NAMES),
        "n_kernels": int(config.n_kernels[0]),
        "n_nodes": t["n_nodes"],
        "n_edges": t["n_edges"],
        "dead_units": t["dead_units"],
        "action_fractions": {m: _fractions(a) for m, a in greedy.items()},
        "n_facing_obstacle": int(facing.sum()),
        "facing_obstacle_actions": {m: _fractions(a[facing]) for m, a in greedy.items()},
        "exploration": {m: float(np.mean(v)) for m, v in t["exploration"].items()},
        "book": "at nodes facing a wall (C) OGK mostly backs away, GGK mostly turns",
    }
    if "ggk" in greedy and "ogk" in greedy:
        out["agreement"] = float(np.mean(greedy["ggk"] == greedy["ogk"]))
    if "cv_sigma" in t:
        out["cv_sigma"] = t["cv_sigma"]
        out["cv_exploration"] = {m: float(np.mean(v)) for m, v in t["cv_exploration"].items()}
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    t = trials[0]
    xy = np.asarray(t["nodes"]) @ _khepera.PROJECTION.T
    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    ax = axes[0]
    edges = np.asarray(t["edges"], dtype=int).reshape(-1, 2)
    w = np.asarray(t["edge_weights"])
    strong = edges[(w < config.edge_threshold) & (edges[:, 0] < edges[:, 1])]
    for i, j in strong:
        ax.plot(xy[[i, j], 0], xy[[i, j], 1], "-", color="0.6", lw=0.4)
    ax.plot(xy[:, 0], xy[:, 1], ".", ms=3, color="tab:blue")
    ax.set_title(f"SOM graph: {t['n_nodes']} nodes, edges < {config.edge_threshold:g} drawn",
                 fontsize=9)  # fmt: skip
    names = summary["actions"]
    colors = ("tab:green", "tab:red", "tab:blue", "tab:orange")
    for ax, method in zip(axes[1:], ("ggk", "ogk"), strict=True):
        if method not in t["greedy"]:
            continue
        a = np.asarray(t["greedy"][method], dtype=int)
        for k in range(4):
            sel = a == k
            ax.scatter(xy[sel, 0], xy[sel, 1], marker=_khepera.ACTION_SYMBOLS[k], s=18,
                       color=colors[k], label=names[k])  # fmt: skip
        ax.set_title(f"{_khepera.METHOD_LABELS[method]} ({summary['n_kernels']} kernels)",
                     fontsize=9)  # fmt: skip
        ax.legend(fontsize=7, loc="upper right")
    for ax in axes:
        ax.set_xlabel("(s5 + s6) - (s1 + s2)   right - left")
        ax.set_ylabel("(s3 + s4) - (s7 + s8)   front - back")
        ax.grid(alpha=0.3)
    return _khepera.save(fig, pathlib.Path(out_dir) / f"{NAME}.png")
