"""Basis functions on the graph an MDP induces: geodesic Gaussian kernels, graph-Laplacian
eigenbases and diffusion wavelets (book ch. 3).

:class:`StateGraph` is the sparse weighted graph of §3.1.1 built from transition samples:
its nodes are the visited states (or, for continuous states, given cluster centres to which
every sample is assigned), and every observed transition between two different nodes is an
undirected edge, weighted 1 (``"uniform"``) or by the Euclidean distance of its ends
(``"euclidean"``). Shortest paths come from :func:`scipy.sparse.csgraph.dijkstra` run from the
kernel centres only, so the cost is ``O(p (n log n + l))`` for ``p`` centres, ``n`` nodes and
``l`` edges; nothing is computed for all pairs.

Every basis is a :class:`~statrl_drake.features.base.StateFeatures` (a batch of states to a
design matrix), usable with :class:`~statrl_drake.features.base.StateActionCopy` (eq. 3.1) and
therefore with every LSPI estimator:

- :class:`GeodesicGaussianKernel`: ``exp(-SP(s, c)^2 / (2 sigma^2))`` (eq. 3.2); off the nodes,
  ``exp(-(ED(s, s~) + SP(s~, c))^2 / (2 sigma^2))`` with ``s~`` the node nearest to ``s``
  (§3.3.2), which is exact on the nodes, so one class serves discrete and continuous states;
- :class:`GraphLaplacianEigenbasis`: the eigenvectors of the smallest eigenvalues of the graph
  Laplacian (§3.2.4, Mahadevan 2005), smoothest first;
- :class:`DiffusionWavelets`: the diffusion wavelet basis of Coifman & Maggioni (2006),
  coarsest first (§3.2.5);
- :class:`ShiftedStateActionFeatures`: any of them extended over actions by the shifting scheme
  of eq. (3.3), ``phi(s, a^(i)) = sum_s' P(s' | s, a^(i)) K(s', c)`` in the slot of ``a^(i)``,
  with ``P`` estimated from the samples.

:func:`graph_centers` places centres: goal states first, the rest uniformly at random on the
remaining nodes (§3.2.2, §3.3.1).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from statrl_drake.data import Episodes, as_action_indices
from statrl_drake.features.base import StateActionCopy, StateFeatures, as_state_batch

__all__ = [
    "GraphNotConnectedError",
    "StateGraph",
    "GraphFeatures",
    "GeodesicGaussianKernel",
    "GraphLaplacianEigenbasis",
    "DiffusionWavelets",
    "ShiftedStateActionFeatures",
    "TerminalMask",
    "graph_centers",
]

_EXACT_TOL = 1e-9
OFF_NODE = ("nearest", "error")


class GraphNotConnectedError(ValueError):
    """The graph has more than one connected component (geodesic distances would be infinite)."""


def _coords(transform, states: np.ndarray) -> np.ndarray:
    x = np.asarray(transform(states) if transform is not None else states, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if not np.all(np.isfinite(x)):
        raise ValueError("state coordinates contain NaN or inf")
    return x


class StateGraph:
    """The undirected weighted graph of an MDP estimated from samples (§3.1.1).

    Build it with :meth:`from_transitions` or :meth:`from_episodes`; the constructor takes
    the finished pieces.

    Parameters
    ----------
    coordinates:
        ``(n, d)`` positions of the nodes in the space where Euclidean distances are taken
        (the states themselves, or their image under ``transform``).
    adjacency:
        ``(n, n)`` symmetric sparse matrix of positive edge weights, zero diagonal.
    transform:
        The batched map from states ``(M, ds)`` to ``(M, d)`` coordinates (``None``: the states
        are the coordinates), applied to every state a feature is evaluated on.
    successor_counts:
        Optional list over actions of ``(n, n)`` sparse counts of observed transitions
        ``node -> node`` under that action (self-transitions included), for
        :meth:`successor_operators`.
    require_connected:
        Raise :class:`GraphNotConnectedError` if the graph is not connected (the book assumes
        it is, §3.1.1).
    """

    def __init__(
        self,
        coordinates: np.ndarray,
        adjacency: sp.spmatrix,
        transform: Callable[[np.ndarray], np.ndarray] | None = None,
        successor_counts: Sequence[sp.spmatrix] | None = None,
        require_connected: bool = True,
    ) -> None:
        x = np.asarray(coordinates, dtype=float)
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[0] < 1 or not np.all(np.isfinite(x)):
            raise ValueError(f"coordinates has shape {x.shape}, expected finite (n, d), n >= 1")
        w = sp.csr_matrix(adjacency, dtype=float)
        n = x.shape[0]
        if w.shape != (n, n):
            raise ValueError(f"adjacency has shape {w.shape}, expected ({n}, {n})")
        if w.nnz and (not np.all(np.isfinite(w.data)) or np.any(w.data <= 0)):
            raise ValueError("edge weights must be positive and finite")
        if abs(w - w.T).sum() > 1e-12 * max(1.0, abs(w).sum()):
            raise ValueError("adjacency must be symmetric (the graph is undirected)")
        if w.diagonal().any():
            raise ValueError("adjacency must have a zero diagonal (no self-loops)")
        self.coordinates = x
        self.adjacency = w
        self.transform = transform
        self.successor_counts = None if successor_counts is None else list(successor_counts)
        self._tree = cKDTree(x)
        if require_connected:
            self.check_connected()

    # ---------------------------------------------------------------- builders
    @classmethod
    def from_transitions(
        cls,
        states: np.ndarray,
        next_states: np.ndarray,
        actions: np.ndarray | None = None,
        n_actions: int | None = None,
        *,
        weights: str = "uniform",
        transform: Callable[[np.ndarray], np.ndarray] | None = None,
        nodes: np.ndarray | None = None,
        require_connected: bool = True,
    ) -> StateGraph:
        """The graph of a batch of transitions ``(s, a, s')``.

        ``nodes=None`` makes every distinct visited state (``s`` or ``s'``) a node: the
        discrete case. For continuous states pass ``nodes``, ``(n, d)`` cluster centres in
        coordinate space (e.g. from k-means or a self-organising map); each sample then
        belongs to its nearest centre and a transition links the centres of its two ends.
        ``weights`` is ``"uniform"`` (every edge 1) or ``"euclidean"`` (the distance of the
        two nodes' coordinates). With ``actions`` (and ``n_actions``), the per-action
        transition counts needed by the shifting scheme of eq. (3.3) are kept.
        """
        if weights not in ("uniform", "euclidean"):
            raise ValueError(f"weights must be 'uniform' or 'euclidean', got {weights!r}")
        s = as_state_batch(states)
        s_next = as_state_batch(next_states, s.shape[1])
        if s.shape[0] != s_next.shape[0] or s.shape[0] == 0:
            raise ValueError(
                f"states and next_states must hold the same number (>= 1) of rows, got "
                f"{s.shape[0]} and {s_next.shape[0]}"
            )
        x, x_next = _coords(transform, s), _coords(transform, s_next)
        if nodes is None:
            coords, inverse = np.unique(np.concatenate([x, x_next]), axis=0, return_inverse=True)
            inverse = np.asarray(inverse).reshape(-1)
            i, j = inverse[: x.shape[0]], inverse[x.shape[0] :]
        else:
            coords = np.asarray(nodes, dtype=float)
            if coords.ndim != 2 or coords.shape[1] != x.shape[1]:
                raise ValueError(
                    f"nodes has shape {coords.shape}, expected (n, {x.shape[1]}) in the "
                    "coordinates of the states"
                )
            tree = cKDTree(coords)
            i, j = tree.query(x)[1], tree.query(x_next)[1]
        n = coords.shape[0]
        moved = i != j
        # One undirected edge per distinct pair of nodes, however often it was traversed.
        pairs = np.unique(
            np.stack([np.minimum(i[moved], j[moved]), np.maximum(i[moved], j[moved])], axis=1),
            axis=0,
        ).reshape(-1, 2)
        if weights == "uniform":
            w = np.ones(pairs.shape[0])
        else:
            w = np.linalg.norm(coords[pairs[:, 0]] - coords[pairs[:, 1]], axis=1)
            w = np.maximum(w, 1e-12)  # distinct nodes may coincide only through round-off
        a = sp.coo_matrix((w, (pairs[:, 0], pairs[:, 1])), shape=(n, n)).tocsr()
        adjacency = (a + a.T).tocsr()
        counts = None
        if actions is not None:
            if n_actions is None:
                raise ValueError("n_actions is needed with actions")
            act = as_action_indices(actions, s.shape[0], int(n_actions))
            counts = [
                sp.coo_matrix(
                    (np.ones(int((act == k).sum())), (i[act == k], j[act == k])), shape=(n, n)
                ).tocsr()
                for k in range(int(n_actions))
            ]
        return cls(coords, adjacency, transform, counts, require_connected)

    @classmethod
    def from_episodes(cls, episodes: Episodes, **kwargs) -> StateGraph:
        """:meth:`from_transitions` on every ``(s_t, a_t, s_{t+1})`` of ``episodes``."""
        tr = episodes.transitions()
        n_actions = episodes.n_actions if episodes.discrete else None
        actions = tr.actions if episodes.discrete else None
        return cls.from_transitions(tr.states, tr.next_states, actions, n_actions, **kwargs)

    # --------------------------------------------------------------- queries
    @property
    def n_nodes(self) -> int:
        return self.coordinates.shape[0]

    @property
    def n_edges(self) -> int:
        return self.adjacency.nnz // 2

    def components(self) -> tuple[int, np.ndarray]:
        """Number of connected components and the component label of every node."""
        return csgraph.connected_components(self.adjacency, directed=False)

    def check_connected(self) -> None:
        """Raise :class:`GraphNotConnectedError` naming the components' sizes."""
        k, labels = self.components()
        if k > 1:
            sizes = np.sort(np.bincount(labels))[::-1]
            raise GraphNotConnectedError(
                f"the graph has {k} connected components of sizes {sizes[:10].tolist()}"
                f"{' ...' if k > 10 else ''}; geodesic distances between them are infinite. "
                "Collect more (or longer) walks, or build with require_connected=False and "
                "keep the largest component"
            )

    def largest_component(self) -> StateGraph:
        """The subgraph of the largest connected component (itself if connected).

        Random walks can leave a few nodes cut off from the rest, e.g. a walk that starts
        next to an absorbing goal and enters it at once; states of the dropped nodes are then
        off the graph and reached through their nearest kept node.
        """
        k, labels = self.components()
        if k == 1:
            return self
        keep = np.flatnonzero(labels == np.argmax(np.bincount(labels)))
        counts = None
        if self.successor_counts is not None:
            counts = [c[keep][:, keep] for c in self.successor_counts]
        return StateGraph(
            self.coordinates[keep],
            self.adjacency[keep][:, keep],
            self.transform,
            counts,
            require_connected=True,
        )

    def locate(self, states: np.ndarray, exact: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Nearest node of each state, ``(M,)`` indices, and the Euclidean distance to it.

        ``exact`` requires every state to be a node (a clear error otherwise).
        """
        x = _coords(self.transform, as_state_batch(states))
        if x.shape[1] != self.coordinates.shape[1]:
            raise ValueError(
                f"states map to {x.shape[1]} coordinates, the graph's nodes have "
                f"{self.coordinates.shape[1]}"
            )
        dist, idx = self._tree.query(x)
        if exact and x.shape[0] and dist.max() > _EXACT_TOL:
            k = int(np.argmax(dist))
            raise ValueError(
                f"state {as_state_batch(states)[k].tolist()} is not a node of the graph "
                f"(distance {dist[k]:.3g} to the nearest); use off_node='nearest'"
            )
        return np.asarray(idx, dtype=np.int64), np.asarray(dist, dtype=float)

    def shortest_paths(self, sources: np.ndarray) -> np.ndarray:
        """Geodesic (shortest-path) distances from each source node, ``(len(sources), n)``.

        Dijkstra from the sources only (:func:`scipy.sparse.csgraph.dijkstra`); unreachable
        nodes are ``inf`` (impossible on a connected graph).
        """
        src = np.asarray(sources, dtype=np.int64).reshape(-1)
        if src.size and (src.min() < 0 or src.max() >= self.n_nodes):
            raise ValueError(f"source nodes must be in [0, {self.n_nodes})")
        return csgraph.dijkstra(self.adjacency, directed=False, indices=src)

    def laplacian(self, normalized: bool = False) -> sp.csr_matrix:
        """``L = D - W``, or ``I - D^-1/2 W D^-1/2`` when ``normalized`` (sparse)."""
        return sp.csr_matrix(csgraph.laplacian(self.adjacency, normed=normalized))

    def successor_operators(self, n_actions: int | None = None) -> list[sp.csr_matrix]:
        """Per action, the empirical ``P(s' | s, a)`` over nodes as ``(n, n)`` sparse rows.

        Estimated from the transition counts the graph was built with. A node whose action was
        never tried keeps its own row (``P(s | s, a) = 1``): the shifted feature of an unseen
        ``(s, a)`` is then the unshifted one.
        """
        if self.successor_counts is None:
            raise ValueError(
                "the graph was built without actions; pass actions and n_actions (or build it "
                "from Episodes with discrete actions) to use the shifting scheme"
            )
        if n_actions is not None and n_actions != len(self.successor_counts):
            raise ValueError(
                f"the graph has counts for {len(self.successor_counts)} actions, not {n_actions}"
            )
        out = []
        eye = sp.identity(self.n_nodes, format="csr")
        for counts in self.successor_counts:
            total = np.asarray(counts.sum(axis=1)).reshape(-1)
            seen = total > 0
            scale = sp.diags(np.where(seen, 1.0 / np.maximum(total, 1.0), 0.0))
            out.append((scale @ counts + sp.diags((~seen).astype(float)) @ eye).tocsr())
        return out

    def __repr__(self) -> str:
        return f"StateGraph(nodes={self.n_nodes}, edges={self.n_edges})"


# ------------------------------------------------------------------ the bases
class GraphFeatures(StateFeatures):
    """A basis given by its values on the graph's nodes, ``node_values (n, p)``.

    A state on a node gets that node's row. Off the nodes (``off_node="nearest"``), the row of
    the nearest node; ``off_node="error"`` refuses such states instead.
    """

    graph: StateGraph
    node_values: np.ndarray
    off_node: str = "nearest"

    def _check_off_node(self, off_node: str) -> None:
        if off_node not in OFF_NODE:
            raise ValueError(f"off_node must be one of {OFF_NODE}, got {off_node!r}")

    @staticmethod
    def _check_n_basis(n_basis: int, n: int) -> int:
        """``n_basis`` as an int, refused unless in ``[1, n]`` (``n`` nodes)."""
        if not 1 <= int(n_basis) <= n:
            raise ValueError(f"n_basis must be in [1, {n}], got {n_basis}")
        return int(n_basis)

    def __call__(self, states: np.ndarray) -> np.ndarray:
        idx, _ = self.graph.locate(states, exact=self.off_node == "error")
        return self.node_values[idx]

    def _state(self) -> dict:
        raise TypeError(
            f"{type(self).__name__} holds a graph and cannot be saved; save the samples "
            "and rebuild it"
        )


def graph_centers(
    graph: StateGraph,
    n_centers: int,
    rng: np.random.Generator,
    goals: np.ndarray | None = None,
    missing_goals: str = "error",
) -> np.ndarray:
    """Node indices of ``n_centers`` kernel centres: the goal states first, the rest drawn
    uniformly without replacement from the other nodes (§3.2.2, §3.3.1).

    ``goals`` are states (``(g, ds)``); each must be a node, unless
    ``missing_goals="skip"``, which leaves out the goals the samples never visited. With
    ``n_centers <= g`` only the first ``n_centers`` goals are used.
    """
    if missing_goals not in ("error", "skip"):
        raise ValueError(f"missing_goals must be 'error' or 'skip', got {missing_goals!r}")
    if int(n_centers) < 1 or int(n_centers) > graph.n_nodes:
        raise ValueError(f"n_centers must be in [1, {graph.n_nodes}], got {n_centers}")
    n_centers = int(n_centers)
    goal_idx = np.zeros(0, dtype=np.int64)
    if goals is not None and np.size(goals):
        goal_idx, dist = graph.locate(goals, exact=missing_goals == "error")
        goal_idx = goal_idx[dist <= _EXACT_TOL]
        goal_idx = np.asarray(list(dict.fromkeys(goal_idx.tolist())), dtype=np.int64)
    if goal_idx.size >= n_centers:
        return goal_idx[:n_centers]
    rest = np.setdiff1d(np.arange(graph.n_nodes), goal_idx)
    picked = rng.choice(rest, size=n_centers - goal_idx.size, replace=False)
    return np.concatenate([goal_idx, picked]).astype(np.int64)


class GeodesicGaussianKernel(GraphFeatures):
    """Geodesic Gaussian kernels ``K(s, c) = exp(-SP(s, c)^2 / (2 sigma^2))`` (eq. 3.2).

    Parameters
    ----------
    graph:
        The MDP-induced graph.
    centers:
        ``(p,)`` node indices of the centres (see :func:`graph_centers`).
    sigma:
        Kernel width (the book's ``sigma``; ``sigma^2`` its variance parameter).
    off_node:
        ``"nearest"``: a state ``s`` off the nodes gets
        ``exp(-(ED(s, s~) + SP(s~, c))^2 / (2 sigma^2))`` with ``s~`` its nearest node, the
        form of §3.3.2 for continuous states (on a node ``ED = 0`` and this is eq. 3.2);
        ``"error"``: only nodes are accepted.

    The distances ``SP(node, c)`` are computed once, by Dijkstra from each centre.
    """

    def __init__(
        self,
        graph: StateGraph,
        centers: np.ndarray,
        sigma: float,
        off_node: str = "nearest",
        _distances: np.ndarray | None = None,
    ) -> None:
        self._check_off_node(off_node)
        c = np.asarray(centers, dtype=np.int64).reshape(-1)
        if c.size == 0:
            raise ValueError("centers must hold at least one node index")
        if not (np.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be a positive finite number, got {sigma}")
        self.graph = graph
        self.centers = c
        self.sigma = float(sigma)
        self.off_node = off_node
        self.distances = graph.shortest_paths(c).T if _distances is None else _distances
        if not np.all(np.isfinite(self.distances)):
            raise GraphNotConnectedError("some node cannot reach a kernel centre")
        self.n_features = c.size

    @property
    def node_values(self) -> np.ndarray:  # type: ignore[override]
        return np.exp(-(self.distances**2) / (2.0 * self.sigma**2))

    @property
    def center_coordinates(self) -> np.ndarray:
        """``(p, d)`` coordinates of the centres (e.g. to place OGKs at the same points)."""
        return self.graph.coordinates[self.centers]

    def __call__(self, states: np.ndarray) -> np.ndarray:
        idx, ed = self.graph.locate(states, exact=self.off_node == "error")
        d = self.distances[idx]
        if self.off_node == "nearest":
            d = d + ed[:, None]
        return np.exp(-(d**2) / (2.0 * self.sigma**2))

    def with_sigma(self, sigma: float) -> GeodesicGaussianKernel:
        """The same centres with another width (the shortest paths are reused)."""
        return GeodesicGaussianKernel(
            self.graph, self.centers, sigma, self.off_node, _distances=self.distances
        )

    def __repr__(self) -> str:
        return f"GeodesicGaussianKernel(p={self.n_features}, sigma={self.sigma:g})"


def _orient(vectors: np.ndarray) -> np.ndarray:
    """Flip each column so that its largest-magnitude entry is positive (a fixed sign)."""
    k = np.argmax(np.abs(vectors), axis=0)
    signs = np.sign(vectors[k, np.arange(vectors.shape[1])])
    signs[signs == 0] = 1.0
    return vectors * signs


class GraphLaplacianEigenbasis(GraphFeatures):
    """Graph-Laplacian eigenbases (GLE, §3.2.4; the proto-value functions of Mahadevan 2005).

    The ``n_basis`` eigenvectors of the smallest eigenvalues of the Laplacian ``L = D - W``
    (``normalized=True``: ``I - D^-1/2 W D^-1/2``), smoothest first: the Dirichlet energy
    ``v^T L v`` of the unit-norm vector ``v`` is its eigenvalue. The vectors are orthonormal;
    each is oriented so that its largest-magnitude entry is positive.

    Solved by sparse shift-invert Lanczos (:func:`scipy.sparse.linalg.eigsh` about a small
    negative shift, which keeps ``L - shift I`` positive definite although ``L`` is singular)
    with a fixed start vector; graphs of at most 400 nodes use a dense solver instead.
    ``eigenvalues_`` holds the eigenvalues.
    """

    def __init__(
        self,
        graph: StateGraph,
        n_basis: int,
        normalized: bool = False,
        off_node: str = "nearest",
    ) -> None:
        self._check_off_node(off_node)
        n = graph.n_nodes
        k = self._check_n_basis(n_basis, n)
        lap = graph.laplacian(normalized)
        if n <= 400 or k >= n - 1:
            vals, vecs = scipy.linalg.eigh(lap.toarray(), subset_by_index=[0, k - 1])
        else:
            from scipy.sparse.linalg import eigsh

            shift = -1e-3 * float(lap.diagonal().max())
            v0 = np.random.default_rng(0).standard_normal(n)
            vals, vecs = eigsh(lap.tocsc(), k=k, sigma=shift, which="LM", v0=v0, tol=1e-10)
        order = np.argsort(vals, kind="stable")
        self.eigenvalues_ = np.maximum(vals[order], 0.0)
        self.node_values = _orient(vecs[:, order])
        self.graph = graph
        self.normalized = bool(normalized)
        self.off_node = off_node
        self.n_features = k

    def __repr__(self) -> str:
        return f"GraphLaplacianEigenbasis(p={self.n_features})"


class DiffusionWavelets(GraphFeatures):
    """Diffusion wavelets (DW, §3.2.5) of Coifman & Maggioni (2006), coarsest first.

    Construction (their algorithm, dense): the diffusion operator is the lazy symmetrised
    random walk ``T = (I + D^-1/2 W D^-1/2) / 2`` (lazy so that its spectrum lies in
    ``[0, 1]``; the grid graphs of ch. 3 are bipartite, and the plain walk's eigenvalue -1
    would never decay). Level 0's scaling functions are the unit vectors on the nodes. At
    level ``j = 0, 1, ...`` the matrix of ``T^(2^j)`` on the scaling space ``Phi_j`` is
    orthonormalised by column-pivoted QR to precision ``tol`` (columns whose pivot is below
    ``tol`` are dropped): its range is ``Phi_{j+1}``, the wavelets ``Psi_j`` are an
    orthonormal basis of the orthogonal complement of ``Phi_{j+1}`` in ``Phi_j``, and
    ``T^(2^(j+1))`` on ``Phi_{j+1}`` is ``Q^T T_j T_j Q``. This stops after ``max_level``
    levels (the book: 10, tolerance 1e-10) or when the scaling space has one function left.

    The dictionary (every scaling function of levels ``1..J`` and every wavelet) is
    over-complete; its size is ``dictionary_size_``. As the basis we take the most global
    functions first in the orthonormal wavelet basis ``Phi_J, Psi_{J-1}, ..., Psi_0``
    (coarsest scaling functions, then wavelets from coarse to fine; within a level, QR
    pivot order), and keep the first ``n_basis``; unlike the whole dictionary, these are
    linearly independent. ``levels_`` gives the level of each kept function (``J`` for
    ``Phi_J``, ``j`` for ``Psi_j``) and ``level_sizes_`` the dimension of each ``Phi_j``.
    """

    def __init__(
        self,
        graph: StateGraph,
        n_basis: int,
        max_level: int = 10,
        tol: float = 1e-10,
        off_node: str = "nearest",
    ) -> None:
        self._check_off_node(off_node)
        n = graph.n_nodes
        self._check_n_basis(n_basis, n)
        if int(max_level) < 1:
            raise ValueError(f"max_level must be >= 1, got {max_level}")
        if not (np.isfinite(tol) and tol > 0):
            raise ValueError(f"tol must be positive, got {tol}")
        w = graph.adjacency
        deg = np.asarray(w.sum(axis=1)).reshape(-1)
        inv_sqrt = np.where(deg > 0, 1.0 / np.sqrt(np.maximum(deg, 1e-300)), 0.0)
        t = 0.5 * (np.eye(n) + (sp.diags(inv_sqrt) @ w @ sp.diags(inv_sqrt)).toarray())
        phi = np.eye(n)  # scaling functions of the current level, as node vectors
        wavelets: list[np.ndarray] = []
        sizes = [n]
        dictionary = 0
        for _ in range(int(max_level)):
            q, r, _ = scipy.linalg.qr(t, pivoting=True, mode="economic")
            rank = int(np.sum(np.abs(np.diag(r)) > tol))
            if rank == 0:
                break
            q = q[:, :rank]
            comp = scipy.linalg.null_space(q.T, rcond=1e-12) if rank < t.shape[0] else None
            wavelets.append(phi @ comp if comp is not None and comp.size else np.zeros((n, 0)))
            phi = phi @ q
            sizes.append(rank)
            dictionary += rank + wavelets[-1].shape[1]
            tq = t @ q
            t = tq.T @ tq  # T^(2^(j+1)) on Phi_{j+1}: (T_j Q)^T (T_j Q), T_j symmetric
            t = 0.5 * (t + t.T)
            if rank <= 1:
                break
        top = len(sizes) - 1
        blocks = [phi] + wavelets[::-1]
        labels = [np.full(phi.shape[1], top)] + [
            np.full(wv.shape[1], j) for j, wv in reversed(list(enumerate(wavelets)))
        ]
        basis = np.concatenate(blocks, axis=1)
        if basis.shape[1] < n_basis:
            raise ValueError(
                f"the wavelet basis has only {basis.shape[1]} functions, n_basis={n_basis}"
            )
        self.node_values = _orient(basis[:, : int(n_basis)])
        self.levels_ = np.concatenate(labels)[: int(n_basis)]
        self.level_sizes_ = sizes
        self.dictionary_size_ = dictionary
        self.graph = graph
        self.max_level = int(max_level)
        self.tol = float(tol)
        self.off_node = off_node
        self.n_features = int(n_basis)

    def __repr__(self) -> str:
        return f"DiffusionWavelets(p={self.n_features}, levels={len(self.level_sizes_) - 1})"


# ------------------------------------------------------------ the shifting scheme
class _ShiftedTable(StateFeatures):
    """``K(s', c_j)`` averaged over ``P(s' | s, a_i)`` for every action, column ``j m + i``."""

    def __init__(self, base: GraphFeatures, table: np.ndarray, n_actions: int) -> None:
        self.base = base
        self.table = table
        self.n_actions = n_actions
        self.n_features = table.shape[1]

    def __call__(self, states: np.ndarray) -> np.ndarray:
        idx, _ = self.base.graph.locate(states, exact=self.base.off_node == "error")
        return self.table[idx]

    def _state(self) -> dict:
        return self.base._state()


class ShiftedStateActionFeatures(StateActionCopy):
    """Graph features extended over actions by the shifting scheme, eq. (3.3).

    ``phi_{i + (j-1) m}(s, a) = I(a = a^(i)) sum_s' P(s' | s, a^(i)) K(s', c^(j))``, zero-based
    column ``j m + i`` like :class:`~statrl_drake.features.base.StateActionCopy`, so the
    learners and policies use it unchanged. ``P`` is the empirical transition of the graph's
    samples (:meth:`StateGraph.successor_operators`; an untried ``(s, a)`` is not shifted),
    or pass ``successors``, a list over actions of ``(n, n)`` row-stochastic matrices over
    the nodes. A state off the nodes uses its nearest node's shifted values.

    ``terminal`` (states, ``(k, ds)``) are states where episodes end, such as an absorbing
    goal: their features are zero, so their value is exactly 0 (the usual treatment of an
    episode's end in least-squares TD). This matters for the shifting scheme: the absorbing
    goal's self-transitions (reward 0) and the moves into the goal (reward 1) would otherwise
    share the feature ``K(goal, c)`` and contradict each other.

    ``state_features`` here returns the ``(M, p m)`` shifted values of every action; the
    ``(s, a)`` design keeps the slot of the taken action.
    """

    def __init__(
        self,
        base: GraphFeatures,
        n_actions: int,
        successors: Sequence[sp.spmatrix] | None = None,
        terminal: np.ndarray | None = None,
    ) -> None:
        if not isinstance(base, GraphFeatures):
            raise TypeError(f"base must be graph features, got {type(base).__name__}")
        m = int(n_actions)
        if m < 1:
            raise ValueError(f"n_actions must be >= 1, got {n_actions}")
        ops = base.graph.successor_operators(m) if successors is None else list(successors)
        if len(ops) != m:
            raise ValueError(f"successors has {len(ops)} matrices, expected {m}")
        values = base.node_values
        n, p = values.shape
        table = np.empty((n, p, m))
        for i, op in enumerate(ops):
            op = sp.csr_matrix(op)
            if op.shape != (n, n):
                raise ValueError(f"successor matrix {i} has shape {op.shape}, expected ({n}, {n})")
            table[:, :, i] = op @ values
        if terminal is not None and np.size(terminal):
            term, dist = base.graph.locate(terminal)
            table[term[dist <= _EXACT_TOL]] = 0.0  # terminal states never visited: no node
        self.base = base
        self.n_actions = m
        self.n_basis = p
        self.state_features = _ShiftedTable(base, table.reshape(n, p * m), m)
        self.n_features = p * m

    def _check_phi(self, phi_s: np.ndarray) -> tuple[int, int]:
        if phi_s.ndim != 2 or phi_s.shape[1] != self.n_features:
            raise ValueError(
                f"shifted features have shape {phi_s.shape}, expected (M, {self.n_features})"
            )
        return phi_s.shape[0], self.n_basis

    def from_state_features(self, phi_s: np.ndarray, actions: np.ndarray) -> np.ndarray:
        m, p = self._check_phi(phi_s)
        a = as_action_indices(actions, m, self.n_actions)
        mask = np.zeros((m, p, self.n_actions))
        mask[np.arange(m), :, a] = 1.0
        return phi_s * mask.reshape(m, -1)

    def all_actions_from_state_features(self, phi_s: np.ndarray) -> np.ndarray:
        m, p = self._check_phi(phi_s)
        eye = np.eye(self.n_actions)
        return np.einsum("kjl,il->kijl", phi_s.reshape(m, p, self.n_actions), eye).reshape(
            m, self.n_actions, self.n_features
        )

    def q_values_from_state_features(self, phi_s: np.ndarray, theta: np.ndarray) -> np.ndarray:
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.n_features,):
            raise ValueError(f"theta has shape {theta.shape}, expected ({self.n_features},)")
        m, p = self._check_phi(phi_s)
        return (phi_s * theta).reshape(m, p, self.n_actions).sum(axis=1)

    def mix_over_actions(self, phi_s: np.ndarray, probs: np.ndarray) -> np.ndarray:
        m, p = self._check_phi(phi_s)
        return (phi_s.reshape(m, p, self.n_actions) * probs[:, None, :]).reshape(m, -1)

    def _state(self) -> dict:
        return self.base._state()

    def __repr__(self) -> str:
        return f"ShiftedStateActionFeatures({self.base!r}, n_actions={self.n_actions})"


class TerminalMask(StateFeatures):
    """State features that are zero at given terminal states (value exactly 0 there).

    ``terminal`` are ``(k, ds)`` states, matched exactly (to 1e-9). Use it to treat an
    absorbing, reward-free goal as the end of an episode with the bases copied over actions
    (eq. 3.1), as :class:`ShiftedStateActionFeatures` does with its ``terminal`` argument.
    """

    def __init__(self, base: StateFeatures, terminal: np.ndarray) -> None:
        t = as_state_batch(terminal, getattr(base, "state_dim", None))
        self.base = base
        self.terminal = t
        self.n_features = base.n_features
        self.state_dim = t.shape[1]

    def __call__(self, states: np.ndarray) -> np.ndarray:
        s = as_state_batch(states, self.state_dim)
        out = np.array(self.base(s), dtype=float, copy=True)
        hit = np.zeros(s.shape[0], dtype=bool)
        for row in self.terminal:
            hit |= np.all(np.abs(s - row) <= _EXACT_TOL, axis=1)
        out[hit] = 0.0
        return out

    def with_sigma(self, sigma: float) -> TerminalMask:
        return TerminalMask(self.base.with_sigma(sigma), self.terminal)

    def _state(self) -> dict:
        raise TypeError("TerminalMask cannot be saved")

    def __repr__(self) -> str:
        return f"TerminalMask({self.base!r}, k={self.terminal.shape[0]})"
