"""The two-joint arm of book §3.3.1 on Drake geometry."""

import numpy as np
import pytest

from statrl_drake.drake.arm import ARM_ACTIONS, TwoJointArm
from statrl_drake.features.graph import StateGraph
from statrl_drake.policies import UniformPolicy


@pytest.fixture(scope="module")
def arm():
    return TwoJointArm()


def test_a_move_into_the_obstacle_is_refused(arm):
    blocked = np.argwhere(arm.blocked_by_collision)
    assert blocked.size, "the obstacle blocks no move"
    deltas = {0: (5, 0), 1: (-5, 0), 2: (0, 5), 3: (0, -5)}
    for k, a in blocked[:: max(1, len(blocked) // 15)]:
        s = arm.states_deg[k]
        target = s + np.array(deltas[int(a)])
        nxt, r = arm.step(s[None, :], [a])
        np.testing.assert_array_equal(nxt[0], s)  # the arm stays
        assert r[0] == 0.0
        # Drake's own verdict: the target or the swept motion collides.
        assert not (arm.config_collision_free(target[None, :])[0]
                    and arm.move_collision_free(s, target))  # fmt: skip


def test_allowed_moves_are_collision_free_and_deterministic(arm):
    rng = np.random.default_rng(0)
    for k in rng.choice(arm.n_states, 20, replace=False):
        for a in range(len(ARM_ACTIONS)):
            if not arm.refused[k, a]:
                t = arm.next_index[k, a]
                assert arm.move_collision_free(arm.states_deg[k], arm.states_deg[t])
                assert np.abs(arm.states_deg[t] - arm.states_deg[k]).sum() == 5.0


def test_goals_touch_the_object_and_reward_on_entering(arm):
    assert arm.goal_indices.size > 0
    assert np.all(arm.goal_distance[arm.goal_indices] <= 0.0)
    goal = np.zeros(arm.n_states, dtype=bool)
    goal[arm.goal_indices] = True
    assert np.all(arm.goal_distance[~goal] > 0.0)
    entering = goal[arm.next_index] & ~goal[:, None]
    np.testing.assert_array_equal(arm.rewards, entering.astype(float))
    assert np.all(arm.next_index[goal] == np.flatnonzero(goal)[:, None])  # absorbing


def test_rollout_is_deterministic_per_seed_and_builds_a_graph(arm):
    a = arm.rollout(UniformPolicy(4), 5, 50, np.random.default_rng(3))
    b = arm.rollout(UniformPolicy(4), 5, 50, np.random.default_rng(3))
    c = arm.rollout(UniformPolicy(4), 5, 50, np.random.default_rng(4))
    np.testing.assert_array_equal(a.states, b.states)
    assert not np.array_equal(a.states, c.states)
    tr = a.transitions()
    nxt, r = arm.step(tr.states, tr.actions)
    np.testing.assert_array_equal(nxt, tr.next_states)
    np.testing.assert_array_equal(r, tr.rewards)
    g = StateGraph.from_episodes(a, transform=arm.coordinates_of, require_connected=False)
    assert g.n_nodes <= arm.n_states


def test_value_iteration_matches_steps_to_goal(arm):
    v, _ = arm.value_iteration()
    steps = arm.greedy_paths(arm.optimal_action_mask().argmax(axis=1), 500)
    ok = steps > 0
    assert ok.sum() == arm.n_states - arm.goal_indices.size  # every state reaches a goal
    np.testing.assert_allclose(v[ok], arm.gamma ** (steps[ok] - 1), rtol=1e-9)
