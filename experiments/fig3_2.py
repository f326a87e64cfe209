"""Figure 3.2: one basis function of each family on the two-room grid world (§3.2.2-3.2.5).

One data set (20 random walks of 500 steps); a GGK and an OGK at the same centre with
``sigma^2 = 30`` (the book's illustration width), placed in the left room beside the
partition so the difference shows: the GGK decays along the maze, the OGK reaches across
the wall. Beside them the ``gle_index``-th smoothest graph-Laplacian eigenvector and the
``dw_index``-th most global diffusion wavelet (zero-based). The summary gives the graph's
size, the eigenvalues shown, and the diffusion-wavelet dictionary size (the book: 1626
functions for its 326 states).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _ch3, stats

from statrl_drake.envs.gridworld import two_room_grid
from statrl_drake.features import GaussianKernel
from statrl_drake.features.graph import (
    DiffusionWavelets,
    GeodesicGaussianKernel,
    GraphLaplacianEigenbasis,
    StateGraph,
)
from statrl_drake.policies import UniformPolicy

NAME = "fig3_2"
REPRODUCES = "Figure 3.2: example GGK, OGK, graph-Laplacian eigenbasis and diffusion wavelet"


@dataclass
class Config:
    n_trials: int = 1
    n_walks: int = 20
    walk_length: int = 500
    sigma2: float = 30.0
    """Kernel variance of the illustration."""
    center: tuple[int, int] = (9, 8)
    """Cell ``(x, y)`` of the kernel centre."""
    gle_index: int = 2
    dw_index: int = 12
    n_dw: int = 40

    def quick(self) -> Config:
        return dataclasses.replace(self, n_walks=10, walk_length=300)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    mdp = two_room_grid()
    data = mdp.rollout(
        UniformPolicy(4), config.n_walks, config.walk_length, np.random.default_rng(seed)
    )
    graph = StateGraph.from_episodes(data, transform=mdp.coordinates_of)
    center, _ = graph.locate(_label(mdp, config))
    sigma = float(np.sqrt(config.sigma2))
    labels = mdp.state_labels[:, None]
    ggk = GeodesicGaussianKernel(graph, center, sigma)
    ogk = GaussianKernel(graph.coordinates[center], sigma, transform=mdp.coordinates_of)
    gle = GraphLaplacianEigenbasis(graph, config.gle_index + 1)
    dw = DiffusionWavelets(graph, max(config.n_dw, config.dw_index + 1))
    return {
        "n_nodes": graph.n_nodes,
        "n_edges": graph.n_edges,
        "ggk": ggk(labels)[:, 0].tolist(),
        "ogk": ogk(labels)[:, 0].tolist(),
        "gle": gle(labels)[:, config.gle_index].tolist(),
        "gle_eigenvalue": float(gle.eigenvalues_[config.gle_index]),
        "dw": dw(labels)[:, config.dw_index].tolist(),
        "dw_level": int(dw.levels_[config.dw_index]),
        "dw_dictionary_size": int(dw.dictionary_size_),
        "dw_level_sizes": [int(s) for s in dw.level_sizes_],
    }


def _label(mdp, config: Config) -> np.ndarray:
    x, y = config.center
    label = mdp.label_at(y - 1, x - 1)
    if label is None:
        raise ValueError(f"center {config.center} is not a free cell")
    return np.array([[float(label)]])


def summarize(config: Config, trials: list[dict]) -> dict:
    t = trials[0]
    keys = ("n_nodes", "n_edges", "gle_eigenvalue", "dw_level", "dw_dictionary_size")
    return {k: t[k] for k in keys} | {"dw_level_sizes": t["dw_level_sizes"]}


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()
    mdp = two_room_grid()
    t = trials[0]
    panels = (
        ("ggk", f"(a) geodesic Gaussian kernel\nsigma^2 = {config.sigma2:g}"),
        ("ogk", f"(b) ordinary Gaussian kernel\nsigma^2 = {config.sigma2:g}"),
        ("gle", f"(c) graph-Laplacian eigenbasis {config.gle_index + 1}"),
        ("dw", f"(d) diffusion wavelet {config.dw_index + 1} (level {t['dw_level']})"),
    )
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4))
    for ax, (key, title) in zip(axes, panels, strict=True):
        cmap = "viridis" if key in ("ggk", "ogk") else "coolwarm"
        im = _ch3.show_grid(ax, mdp, np.asarray(t[key]), title, cmap=cmap)
        if cmap == "coolwarm":
            lim = float(np.max(np.abs(t[key])))
            im.set_clim(-lim, lim)
        fig.colorbar(im, ax=ax, shrink=0.75)
    return _ch3.save(fig, pathlib.Path(out_dir) / f"{NAME}.png")
