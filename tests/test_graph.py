"""MDP-induced graphs and the bases on them (book ch. 3)."""

from collections import deque

import numpy as np
import pytest
import scipy.sparse as sp

from statrl_drake.envs import GridMaze
from statrl_drake.envs.gridworld import two_room_grid
from statrl_drake.features import GaussianKernel, StateActionCopy
from statrl_drake.features.graph import (
    DiffusionWavelets,
    GeodesicGaussianKernel,
    GraphLaplacianEigenbasis,
    GraphNotConnectedError,
    ShiftedStateActionFeatures,
    StateGraph,
    TerminalMask,
    graph_centers,
)
from statrl_drake.policies import GreedyPolicy, UniformPolicy
from statrl_drake.value import policy_iteration


def _grid_graph(layout, seed=0, n=30, t=400):
    mdp = GridMaze(layout)
    data = mdp.rollout(UniformPolicy(4), n, t, np.random.default_rng(seed))
    return mdp, data, StateGraph.from_episodes(data, transform=mdp.coordinates_of)


def _bfs(mdp, start):
    dist = {start: 0}
    queue = deque([start])
    while queue:
        k = queue.popleft()
        for other in mdp.neighbours(k).values():
            if other not in dist:
                dist[other] = dist[k] + 1
                queue.append(other)
    return dist


LAYOUT = ("....#....", "....#....", ".........", "....#..G.")


def test_shortest_paths_equal_bfs_on_a_small_grid():
    mdp, _, g = _grid_graph(LAYOUT)
    assert g.n_nodes == mdp.n_states
    nodes, _ = g.locate(mdp.state_labels[:, None], exact=True)
    for start in (1, 7, mdp.n_states):
        sp_dist = g.shortest_paths(nodes[[start - 1]])[0]
        bfs = _bfs(mdp, start)
        for label, d in bfs.items():
            # the goal is absorbing, but the graph is undirected: moves into it are edges
            assert sp_dist[nodes[label - 1]] == d


def test_euclidean_weights_and_open_grid_distances():
    open_grid = ("....", "....", "...G")
    mdp, data, g = _grid_graph(open_grid)
    ge = StateGraph.from_episodes(data, transform=mdp.coordinates_of, weights="euclidean")
    np.testing.assert_allclose(ge.adjacency.data, 1.0)
    # On an open grid the geodesic distance is the L1 one; along a row it is Euclidean.
    row = [k for k in range(mdp.n_states) if mdp.coordinates[k, 1] == 1]
    nodes, _ = g.locate(mdp.state_labels[row][:, None], exact=True)
    d = g.shortest_paths(nodes[:1])[0][nodes]
    np.testing.assert_allclose(d, np.abs(mdp.coordinates[row, 0] - mdp.coordinates[row[0], 0]))


def test_ggk_equals_ogk_where_geodesic_and_euclidean_distances_coincide():
    # A one-row corridor: the path distance is the Euclidean one.
    mdp, _, g = _grid_graph(("........G",), n=10, t=200)
    centers = np.array([0, 4, 8])
    ggk = GeodesicGaussianKernel(g, centers, sigma=2.0)
    ogk = GaussianKernel(g.coordinates[centers], 2.0, transform=mdp.coordinates_of)
    labels = mdp.state_labels[:, None]
    np.testing.assert_allclose(ggk(labels), ogk(labels), atol=1e-12)
    # Across a wall they differ: the geodesic kernel is smaller.
    mdp2, _, g2 = _grid_graph(LAYOUT)
    c = g2.locate(np.array([[1.0]]), exact=True)[0]
    ggk2 = GeodesicGaussianKernel(g2, c, 2.0)
    ogk2 = GaussianKernel(g2.coordinates[c], 2.0, transform=mdp2.coordinates_of)
    lab = mdp2.state_labels[:, None]
    assert np.all(ggk2(lab) <= ogk2(lab) + 1e-12)
    assert np.any(ggk2(lab) < ogk2(lab) - 1e-3)


def test_off_node_form_adds_the_euclidean_distance_to_the_nearest_node():
    mdp, _, g = _grid_graph(("........G",), n=10, t=200)
    ggk = GeodesicGaussianKernel(g, np.array([0]), sigma=1.5)
    # coordinates (x, y) with y = 1: a state at x = 3.25 is 0.25 from node x = 3
    graph = StateGraph(g.coordinates, g.adjacency)  # continuous states = coordinates
    k = GeodesicGaussianKernel(graph, ggk.centers, 1.5)
    x = np.array([[3.25, 1.0]])
    idx = int(np.argmin(np.abs(graph.coordinates[:, 0] - 3.0)))
    expected = np.exp(-((0.25 + ggk.distances[idx, 0]) ** 2) / (2 * 1.5**2))
    np.testing.assert_allclose(k(x), [[expected]])
    with pytest.raises(ValueError, match="not a node"):
        GeodesicGaussianKernel(graph, ggk.centers, 1.5, off_node="error")(x)


def test_shifting_scheme_features_move_with_the_next_state():
    mdp, _, g = _grid_graph(LAYOUT)
    centers = graph_centers(g, 5, np.random.default_rng(1))
    ggk = GeodesicGaussianKernel(g, centers, 2.0)
    f = ShiftedStateActionFeatures(ggk, 4)
    labels = mdp.state_labels[:, None]
    nxt = mdp.transitions.argmax(axis=2)  # deterministic next state index per (s, a)
    for a in range(4):
        phi = f(labels, np.full(mdp.n_states, a))
        expected = ggk(mdp.state_labels[nxt[:, a]][:, None])
        np.testing.assert_allclose(phi[:, a::4], expected, atol=1e-12)
        others = [i for i in range(4) if i != a]
        assert np.all(phi.reshape(-1, 5, 4)[:, :, others] == 0)
    # q_values and all_actions agree with the per-action design
    theta = np.random.default_rng(0).standard_normal(f.n_features)
    q = f.q_values(labels, theta)
    all_a = f.all_actions(labels)
    np.testing.assert_allclose(all_a @ theta, q)
    for a in range(4):
        np.testing.assert_allclose(f(labels, np.full(mdp.n_states, a)) @ theta, q[:, a])


def test_gle_orthonormal_and_ordered_by_smoothness():
    _, _, g = _grid_graph(LAYOUT)
    gle = GraphLaplacianEigenbasis(g, 10)
    v = gle.node_values
    np.testing.assert_allclose(v.T @ v, np.eye(10), atol=1e-8)
    energy = np.einsum("ij,ij->j", v, g.laplacian() @ v)
    assert np.all(np.diff(energy) >= -1e-9)
    np.testing.assert_allclose(energy, gle.eigenvalues_, atol=1e-8)
    assert abs(energy[0]) < 1e-9  # the constant vector


def test_gle_sparse_solver_matches_dense_on_a_larger_graph():
    layout = tuple("." * 25 for _ in range(19)) + ("." * 24 + "G",)
    _, _, g = _grid_graph(layout, n=40, t=1500)
    assert g.n_nodes > 400
    gle = GraphLaplacianEigenbasis(g, 6)
    dense = np.linalg.eigvalsh(g.laplacian().toarray())[:6]
    np.testing.assert_allclose(gle.eigenvalues_, np.maximum(dense, 0), atol=1e-7)
    v = gle.node_values
    np.testing.assert_allclose(v.T @ v, np.eye(6), atol=1e-7)


def test_diffusion_wavelets_are_orthonormal_and_coarse_first():
    _, _, g = _grid_graph(LAYOUT)
    dw = DiffusionWavelets(g, g.n_nodes)
    v = dw.node_values
    np.testing.assert_allclose(v.T @ v, np.eye(g.n_nodes), atol=1e-8)
    assert np.all(np.diff(dw.levels_) <= 0)
    assert dw.dictionary_size_ > g.n_nodes  # over-complete dictionary
    sizes = dw.level_sizes_
    assert sizes[0] == g.n_nodes and all(b <= a for a, b in zip(sizes, sizes[1:], strict=False))


def test_disconnected_graph_is_a_clear_error():
    s = np.array([[0.0], [1.0], [5.0], [6.0]])
    s_next = np.array([[1.0], [0.0], [6.0], [5.0]])
    with pytest.raises(GraphNotConnectedError, match="2 connected components"):
        StateGraph.from_transitions(s, s_next)
    g = StateGraph.from_transitions(
        np.vstack([s, [[6.0]]]), np.vstack([s_next, [[7.0]]]), require_connected=False
    )
    assert g.components()[0] == 2
    big = g.largest_component()
    np.testing.assert_array_equal(big.coordinates[:, 0], [5.0, 6.0, 7.0])
    assert big.n_edges == 2
    with pytest.raises(ValueError, match="symmetric"):
        StateGraph(np.zeros((2, 1)), sp.csr_matrix(np.array([[0.0, 1.0], [0.0, 0.0]])))


def test_centres_goals_first_and_deterministic_per_seed():
    mdp, _, g = _grid_graph(LAYOUT)
    goal = np.array([[float(mdp.goal)]])
    a = graph_centers(g, 6, np.random.default_rng(3), goals=goal)
    b = graph_centers(g, 6, np.random.default_rng(3), goals=goal)
    np.testing.assert_array_equal(a, b)
    assert a[0] == g.locate(goal, exact=True)[0][0] and len(set(a.tolist())) == 6
    assert not np.array_equal(a, graph_centers(g, 6, np.random.default_rng(4), goals=goal))


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::statrl_drake.value.IllConditionedWarning")
def test_lspi_with_ggk_finds_the_optimal_policy_in_the_two_room_grid():
    mdp = two_room_grid()
    rng = np.random.default_rng(0)
    data = mdp.rollout(UniformPolicy(4), 20, 500, rng)
    g = StateGraph.from_episodes(data, transform=mdp.coordinates_of)
    goal = np.array([[float(mdp.goal)]])
    centers = graph_centers(g, 40, rng, goals=goal)
    ggk = ShiftedStateActionFeatures(GeodesicGaussianKernel(g, centers, 5.0), 4, terminal=goal)
    ogk = StateActionCopy(
        TerminalMask(GaussianKernel(g.coordinates[centers], 5.0, mdp.coordinates_of), goal), 4
    )
    mask = mdp.optimal_action_mask()
    frac = {}
    for name, f in (("ggk", ggk), ("ogk", ogk)):
        result = policy_iteration(f, 0.9, episodes=data, max_iterations=8)
        assert isinstance(result.policy, GreedyPolicy)
        a = result.policy.greedy_actions(mdp.state_labels[:, None])
        frac[name] = mask[np.arange(mdp.n_states), a].mean()
    assert frac["ggk"] > frac["ogk"]
