"""Tabular tasks: the ch. 1 maze, the ch. 4/5 chain walks, and the exact solvers behind them.

Ground truth is checked against closed forms (``0.9 ** steps``, Bellman fixed points,
backward recursion) and Monte-Carlo estimates are held to bounds derived from their
standard errors, never to numbers copied from an earlier run.
"""

from __future__ import annotations

import itertools
from collections import deque

import numpy as np
import pytest
from _helpers import check_rollouts_follow_the_seed

from statrl_drake.data import Episodes
from statrl_drake.envs import (
    BOOK_MAZE_LAYOUT,
    GridMaze,
    TabularMDP,
    book_maze,
    chain_policy,
    chain_reward_profile_ch5,
    chain_walk_ch4,
    chain_walk_ch5,
)
from statrl_drake.features.base import GaussianKernel, StateActionCopy
from statrl_drake.policies import DiscretePolicy, GibbsPolicy, TabularPolicy, UniformPolicy

N, S, E, W = range(4)
L, R = range(2)


@pytest.fixture(scope="module")
def maze() -> GridMaze:
    return book_maze()


@pytest.fixture(scope="module")
def chain5() -> TabularMDP:
    return chain_walk_ch5()


# ----------------------------------------------------------------- the ch. 1 maze
def test_maze_matches_every_statement_of_chapter_one(maze: GridMaze) -> None:
    assert maze.n_states == 21 and maze.n_actions == 4 and maze.gamma == 0.9
    assert maze.goal == 17
    for state, expected in {7: {2, 6, 8}, 2: {1, 3, 7}, 6: {1, 7}, 8: {3, 7, 9}}.items():
        assert set(maze.neighbours(state).values()) == expected, state
    # The goal is entered eastward from 12 or northward from 18, and from nowhere else.
    assert maze.neighbours(17) == {"W": 12, "S": 18}
    assert maze.transitions[12 - 1, E, 17 - 1] == 1.0
    assert maze.transitions[18 - 1, N, 17 - 1] == 1.0
    paid = np.argwhere(maze.rewards * maze.transitions > 0)
    assert {(s + 1, a, t + 1) for s, a, t in paid} == {(12, E, 17), (18, N, 17)}
    v = maze.book_values()
    assert v[12 - 1] == pytest.approx(0.9, abs=1e-12)
    assert v[18 - 1] == pytest.approx(0.9, abs=1e-12)
    assert v[13 - 1] == pytest.approx(0.81, abs=1e-12)
    assert v[19 - 1] == pytest.approx(0.81, abs=1e-12)


def test_maze_value_iteration_equals_discounted_steps_closed_form(maze: GridMaze) -> None:
    steps = maze.steps_to_goal()
    assert np.all(steps >= 0), "every state must reach the goal"
    np.testing.assert_allclose(maze.book_values(), 0.9**steps, rtol=0, atol=1e-12)
    v, q, n_iter = maze.value_iteration()
    off_goal = steps > 0
    np.testing.assert_allclose(v[off_goal], 0.9 ** (steps[off_goal] - 1), rtol=0, atol=1e-12)
    assert v[maze.goal - 1] == 0.0
    assert n_iter <= steps.max() + 2  # deterministic: exact after the longest path


def test_maze_moves_are_deterministic_and_bumps_stay(maze: GridMaze) -> None:
    assert set(np.unique(maze.transitions)) == {0.0, 1.0}
    # State 1 is the north-west corner: N and W bump into the border.
    assert maze.transitions[0, N, 0] == 1.0 and maze.transitions[0, W, 0] == 1.0
    # State 6 has an obstacle to its east.
    assert maze.transitions[6 - 1, E, 6 - 1] == 1.0
    # The goal is absorbing and pays nothing once reached.
    g = maze.goal - 1
    assert np.all(maze.transitions[g, :, g] == 1.0) and np.all(maze.rewards[g] == 0.0)
    assert maze.initial[g] == 0.0 and maze.initial.sum() == pytest.approx(1.0)


def test_maze_optimal_actions_follow_shortest_paths(maze: GridMaze) -> None:
    mask = maze.optimal_action_mask()
    steps = maze.steps_to_goal()
    nxt = np.argmax(maze.transitions, axis=2)
    for k in range(maze.n_states):
        if k == maze.goal - 1:
            continue
        shortest = steps[nxt[k]] == steps[k] - 1
        np.testing.assert_array_equal(mask[k], shortest, err_msg=f"state {k + 1}")
    # State 1 can go south (via 2) or east (via 6): a genuine tie.
    assert mask[0, S] and mask[0, E]
    greedy = maze.optimal_policy()
    assert np.all(mask[np.arange(maze.n_states), greedy])
    assert np.all(greedy == np.argmax(mask, axis=1))  # lowest index among ties
    # Following it from every start reaches the goal after exactly steps_to_goal moves.
    policy = TabularPolicy.deterministic(greedy, 4)
    ep = maze.rollout(policy, 21, 15, np.random.default_rng(0), initial_states=np.arange(1, 22))
    first_reward = np.where(ep.rewards.any(axis=1), np.argmax(ep.rewards > 0, axis=1) + 1, 0)
    np.testing.assert_array_equal(first_reward, steps)


def test_maze_layout_is_the_minimal_one_consistent_with_the_text() -> None:
    """Re-run the derivation of the layout: every grid with few obstacles, checked."""
    found = []
    for n_rows, n_cols in itertools.product(range(3, 9), repeat=2):
        n_blocked = n_rows * n_cols - 21
        if not 0 <= n_blocked <= 4:
            continue
        cells = [(r, c) for r in range(n_rows) for c in range(n_cols)]
        for blocked in itertools.combinations(cells, n_blocked):
            for column_major in (True, False):
                if _fits_chapter_one(n_rows, n_cols, set(blocked), column_major):
                    found.append((n_rows, n_cols, blocked, column_major))
    # No thin walls are needed only on 5x5 grids with 4 obstacles, numbered column-major.
    assert found and all(f[:2] == (5, 5) and f[3] for f in found)
    ours = tuple(
        (r, c)
        for r, row in enumerate(BOOK_MAZE_LAYOUT)
        for c, ch in enumerate(row.replace(" ", ""))
        if ch == "#"
    )
    assert (5, 5, ours, True) in found
    straight = [
        f
        for f in found
        if len({c for _, c in f[2]}) == 1 and max(r for r, _ in f[2]) - min(r for r, _ in f[2]) == 3
    ]
    assert [f[2] for f in straight] == [ours]


def _fits_chapter_one(n_rows: int, n_cols: int, blocked: set, column_major: bool) -> bool:
    if column_major:
        order = [(r, c) for c in range(n_cols) for r in range(n_rows)]
    else:
        order = [(r, c) for r in range(n_rows) for c in range(n_cols)]
    free = [cell for cell in order if cell not in blocked]
    label = {cell: k + 1 for k, cell in enumerate(free)}
    where = {k: cell for cell, k in label.items()}

    def neighbours(k: int) -> dict[tuple[int, int], int]:
        r, c = where[k]
        steps = ((-1, 0), (1, 0), (0, 1), (0, -1))
        return {d: label[(r + d[0], c + d[1])] for d in steps if (r + d[0], c + d[1]) in label}

    stated = {7: {2, 6, 8}, 2: {1, 3, 7}, 6: {1, 7}, 8: {3, 7, 9}}
    if any(set(neighbours(k).values()) != v for k, v in stated.items()):
        return False
    if neighbours(17) != {(0, -1): 12, (1, 0): 18}:
        return False
    dist = {17: 0}
    queue = deque([17])
    while queue:
        k = queue.popleft()
        for other in neighbours(k).values():
            if other not in dist:
                dist[other] = dist[k] + 1
                queue.append(other)
    return len(dist) == 21 and dist[13] == dist[19] == 2


def test_maze_coordinates_feed_gaussian_kernels(maze: GridMaze) -> None:
    xy = maze.coordinates_of(np.array([[1.0], [17.0], [11.0]]))
    np.testing.assert_array_equal(xy, [[1, 1], [5, 1], [3, 5]])
    kernel = GaussianKernel(maze.coordinates, sigma=1.0, transform=maze.coordinates_of)
    phi = kernel(maze.state_labels[:, None])
    assert phi.shape == (21, 21)
    np.testing.assert_allclose(np.diag(phi), 1.0)


# ------------------------------------------------------------------ chain walks
def test_chain_walks_follow_sections_4_2_4_and_5_1_5() -> None:
    c4, c5 = chain_walk_ch4(), chain_walk_ch5()
    for mdp, success in ((c4, 0.9), (c5, 0.8)):
        assert (mdp.n_states, mdp.n_actions, mdp.gamma) == (10, 2, 0.9)
        p = mdp.transitions
        assert p[0, R, 1] == pytest.approx(success) and p[0, R, 0] == pytest.approx(1 - success)
        # Interior failure goes the other way (Lagoudakis & Parr's chain walk).
        assert p[4, R, 5] == pytest.approx(success) and p[4, R, 3] == pytest.approx(1 - success)
        assert p[9, R, 9] == pytest.approx(success) and p[9, L, 8] == pytest.approx(success)
        np.testing.assert_allclose(mdp.initial, 0.1)
    assert np.all(c4.rewards[:, :, [0, 9]] == 1.0) and np.all(c4.rewards[:, :, 1:9] == 0.0)
    f = chain_reward_profile_ch5()
    assert f.shape == (10,) and f.min() >= 0 and f.max() == 1.0
    np.testing.assert_array_equal(c5.rewards, np.broadcast_to(f, (10, 2, 10)))
    stay = chain_walk_ch4(failure="stay")
    assert stay.transitions[4, R, 4] == pytest.approx(0.1)


def test_chain5_profile_makes_the_third_evaluation_policy_optimal(chain5: TabularMDP) -> None:
    assert "".join("LR"[a] for a in chain5.optimal_policy()) == "LLLLRRRRRR"
    table = chain_policy("RLLLLLRRRR", epsilon=0.1)
    np.testing.assert_allclose(table[0], [0.05, 0.95])
    np.testing.assert_allclose(table[1], [0.95, 0.05])


@pytest.mark.parametrize("make", [book_maze, chain_walk_ch4, chain_walk_ch5])
def test_transition_tensors_are_stochastic(make) -> None:
    mdp = make()
    assert np.all(mdp.transitions >= 0)
    np.testing.assert_allclose(mdp.transitions.sum(axis=2), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mdp.state_transition_matrix(UniformPolicy(mdp.n_actions)).sum(1), 1)


# ---------------------------------------------------------------- exact solvers
def _gibbs_on_chain(seed: int) -> GibbsPolicy:
    kernels = GaussianKernel(np.array([1.0, 5.0, 10.0]), sigma=3.0)
    theta = np.random.default_rng(seed).standard_normal(6)
    return GibbsPolicy(StateActionCopy(kernels, 2), theta, tau=0.5)


@pytest.mark.parametrize("make", [book_maze, chain_walk_ch4, chain_walk_ch5])
def test_values_are_bellman_fixed_points(make) -> None:
    mdp = make()
    policy = UniformPolicy(mdp.n_actions) if mdp.n_states == 21 else _gibbs_on_chain(1)
    v, q = mdp.policy_evaluation(policy)
    np.testing.assert_allclose(mdp.bellman_q(q, policy), q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, np.sum(mdp.policy_table(policy) * q, axis=1), atol=1e-12)
    v_star, q_star, _ = mdp.value_iteration()
    np.testing.assert_allclose(mdp.bellman_q(q_star), q_star, rtol=0, atol=1e-10)
    np.testing.assert_allclose(v_star, q_star.max(axis=1))
    # The optimal policy's exact value is V*, and no policy beats it.
    greedy = TabularPolicy.deterministic(mdp.optimal_policy(), mdp.n_actions)
    np.testing.assert_allclose(mdp.policy_evaluation(greedy)[0], v_star, atol=1e-10)
    assert np.all(v <= v_star + 1e-10)


def test_finite_horizon_values_converge_to_policy_evaluation(chain5: TabularMDP) -> None:
    policy = chain_policy("LLLLRRRRRR", 0.1)
    v, _ = chain5.policy_evaluation(policy)
    v_t = chain5.finite_horizon_values(policy, 400)
    np.testing.assert_allclose(v_t, v, rtol=0, atol=1e-12)
    v_1 = chain5.finite_horizon_values(policy, 1)
    np.testing.assert_allclose(v_1, np.sum(policy * chain5.expected_reward(), axis=1))


def test_policy_evaluation_matches_monte_carlo(chain5: TabularMDP) -> None:
    policy = _gibbs_on_chain(3)
    v, _ = chain5.policy_evaluation(policy)
    n_per_state, horizon = 400, 150  # gamma^150 / (1 - gamma) < 2e-6: truncation is negligible
    starts = np.repeat(chain5.state_labels, n_per_state)
    ep = chain5.rollout(
        policy, starts.size, horizon, np.random.default_rng(11), initial_states=starts
    )
    returns = ep.returns(chain5.gamma).reshape(chain5.n_states, n_per_state)
    mean = returns.mean(axis=1)
    stderr = returns.std(axis=1, ddof=1) / np.sqrt(n_per_state)
    truncation = chain5.gamma**horizon / (1 - chain5.gamma)
    # Five standard errors per state: fails for a wrong model, passes for noise (p ~ 6e-6).
    assert np.all(np.abs(mean - v) <= 5 * stderr + truncation), (mean - v) / stderr
    # And the finite-horizon value is the exact mean over p0 for the book's T = 10.
    ep10 = chain5.rollout(policy, 20_000, 10, np.random.default_rng(12))
    r10 = ep10.returns(chain5.gamma)
    exact = chain5.expected_return(policy, horizon=10)
    assert abs(r10.mean() - exact) <= 5 * r10.std(ddof=1) / np.sqrt(r10.size)


# --------------------------------------------------------------------- rollouts
def test_rollout_is_deterministic_per_seed(chain5: TabularMDP, maze: GridMaze) -> None:
    for mdp, policy in ((chain5, _gibbs_on_chain(0)), (maze, UniformPolicy(4))):
        check_rollouts_follow_the_seed(mdp, policy, 50, 20, seed=5)


def test_rollout_output_is_a_valid_episode_batch(chain5: TabularMDP) -> None:
    policy = _gibbs_on_chain(2)
    ep = chain5.rollout(policy, 30, 12, np.random.default_rng(0))
    assert isinstance(ep, Episodes) and ep.n_actions == 2
    assert ep.states.shape == (30, 13, 1) and ep.actions.shape == (30, 12, 1)
    assert set(np.unique(ep.states)) <= set(chain5.state_labels)
    tr = ep.transitions()
    np.testing.assert_allclose(ep.logp_behavior.T.ravel(), policy.log_prob(tr.states, tr.actions))
    idx = chain5.state_index(tr.states)
    nxt = chain5.state_index(tr.next_states)
    np.testing.assert_array_equal(tr.rewards, chain5.rewards[idx, tr.actions, nxt])
    fixed = chain5.rollout(policy, 4, 3, np.random.default_rng(0), initial_states=7)
    np.testing.assert_array_equal(fixed.states[:, 0, 0], 7.0)


def test_rollout_transition_frequencies_match_the_model(chain5: TabularMDP) -> None:
    ep = chain5.rollout(UniformPolicy(2), 500, 100, np.random.default_rng(21))
    tr = ep.transitions()
    s, a, s2 = chain5.state_index(tr.states), tr.actions, chain5.state_index(tr.next_states)
    counts = np.zeros(chain5.transitions.shape)
    np.add.at(counts, (s, a, s2), 1)
    n_sa = counts.sum(axis=2, keepdims=True)
    expected = n_sa * chain5.transitions
    assert np.all(counts[expected == 0] == 0), "a transition the model forbids occurred"
    support = expected > 0
    chi2 = np.sum((counts[support] - expected[support]) ** 2 / expected[support])
    dof = int(support.sum() - (n_sa > 0).sum())
    # Chi-square with dof degrees of freedom: mean dof, sd sqrt(2 dof); allow 5 sd.
    assert chi2 < dof + 5 * np.sqrt(2 * dof), (chi2, dof)
    # Initial states are uniform too.
    first = np.bincount(chain5.state_index(ep.states[:, 0]), minlength=10)
    assert np.sum((first - 50) ** 2 / 50) < 9 + 5 * np.sqrt(18)


class _SampleOnly(DiscretePolicy):
    """A discrete policy with no density, to check logp_behavior is left out."""

    n_actions = 2
    n_params = 0

    def sample(self, states, rng):
        return np.ones(np.shape(states)[0], dtype=np.int64)

    def log_prob(self, states, actions):
        raise NotImplementedError


def test_rollout_without_log_prob_leaves_logp_empty(chain5: TabularMDP) -> None:
    ep = chain5.rollout(_SampleOnly(), 3, 4, np.random.default_rng(0))
    assert ep.logp_behavior is None and np.all(ep.actions == 1)


# -------------------------------------------------------------------- bad inputs
def test_bad_models_raise_clear_errors() -> None:
    p = chain_walk_ch4().transitions.copy()
    r = np.zeros_like(p)
    bad = p.copy()
    bad[3, 1, 0] += 0.1
    with pytest.raises(ValueError, match=r"transitions\[3, 1, :\] sums to"):
        TabularMDP(bad, r, 0.9)
    with pytest.raises(ValueError, match="expected \\(S, A, S\\)"):
        TabularMDP(p[:, :, :5], r, 0.9)
    with pytest.raises(ValueError, match="rewards has shape"):
        TabularMDP(p, r[:, :1], 0.9)
    with pytest.raises(ValueError, match="gamma"):
        TabularMDP(p, r, 1.0)
    with pytest.raises(ValueError, match="initial has shape"):
        TabularMDP(p, r, 0.9, initial=np.ones(3) / 3)
    with pytest.raises(ValueError, match="exactly one goal"):
        GridMaze([". .", ". ."])
    with pytest.raises(ValueError, match="unknown cell"):
        GridMaze([". G", ". x"])


def test_bad_policies_and_arguments_raise_clear_errors(chain5: TabularMDP) -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n_actions=4, expected 2"):
        chain5.rollout(UniformPolicy(4), 2, 3, rng)
    with pytest.raises(ValueError, match="n_actions=4, expected 2"):
        chain5.policy_evaluation(UniformPolicy(4))
    with pytest.raises(ValueError, match="policy table has shape"):
        chain5.policy_evaluation(np.full((10, 3), 1 / 3))
    with pytest.raises(ValueError, match="distribution over actions"):
        chain5.policy_evaluation(np.full((10, 2), 0.7))
    with pytest.raises(TypeError, match="numpy Generator"):
        chain5.rollout(UniformPolicy(2), 2, 3, 0)
    with pytest.raises(ValueError, match="state labels"):
        chain5.rollout(UniformPolicy(2), 2, 3, rng, initial_states=11)
    with pytest.raises(ValueError, match="horizon"):
        chain5.rollout(UniformPolicy(2), 2, 0, rng)
    with pytest.raises(RuntimeError, match="did not converge"):
        chain5.value_iteration(max_iter=3)
    with pytest.raises(ValueError, match="no coordinates"):
        TabularMDP(chain5.transitions, chain5.rewards, 0.9).coordinates_of(np.ones((1, 1)))


def test_fig1_8_experiment_reproduces_the_values(tmp_path) -> None:
    from statrl_drake.experiments import fig1_8

    config = fig1_8.Config().quick()
    trials = [fig1_8.run_trial(config, seed) for seed in (0, 1)]
    summary = fig1_8.summarize(config, trials)
    assert summary["max_abs_value_error"] < 1e-12
    assert summary["rollouts_all_shortest"]
    assert summary["values_by_state"]["12"] == pytest.approx(0.9)
    paths = fig1_8.plot(config, trials, summary, tmp_path)
    assert all(p.exists() and p.stat().st_size > 0 for p in paths)
