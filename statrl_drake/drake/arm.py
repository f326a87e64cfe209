"""The two-joint planar arm among obstacles of book §3.3.1, on Drake geometry.

:class:`TwoJointArm` builds the robot and its workspace from ``systems/two_joint_arm.yaml``
(model directives into ``models/urdf/two_joint_arm.urdf`` and ``arm_workspace.urdf``) as a
Drake ``RobotDiagram`` (MultibodyPlant + SceneGraph), and turns it into the book's
deterministic grid task. Every collision question is answered by Drake: which joint-angle
grid points are collision-free (``SceneGraphCollisionChecker.CheckConfigsCollisionFree``),
which 5-degree moves are free along the whole swept motion
(``CheckEdgesCollisionFree``, configurations ``edge_step_deg`` apart), and where the hand
touches the object (the signed distance of their geometries from SceneGraph's
``QueryObject``). The task tables are computed once, at construction; rollouts are then
batched numpy, like :class:`~statrl_drake.envs.tabular.TabularMDP`'s.

**Observation.** ``(theta1, theta2)`` in degrees: the shoulder angle from the world's +x
axis (positive towards +z: the arm moves in the x-z plane, the plane Meshcat's 2-D view
shows) and the elbow angle relative to the upper arm, on the scenario's 5-degree grid.

**Action.** ``0..3``: shoulder +5, shoulder -5, elbow +5, elbow -5 degrees
(:data:`ARM_ACTIONS`).

**Dynamics.** Deterministic. A move leaving the grid, ending in collision, or whose swept
arm hits the obstacle is refused: the arm stays where it is. The states are the
collision-free grid points connected by free moves to the start ``A`` (grid points that
only free moves from elsewhere cannot reach would be a separate task).

**Reward.** ``+1`` for a move that brings the hand into contact with the object (a *goal*
state: signed distance at most ``touch.distance``); the object itself is left out of the
motion checks so the hand may touch it. Goal states are absorbing with reward 0, which
stands for the end of the episode (as in :class:`~statrl_drake.envs.maze.GridMaze`).

**Start state.** Uniform over the non-goal states (the book draws a random start for each
series of random moves); ``start`` is the fixed start ``A`` of figs. 3.6-3.9.

**Gymnasium.** None: the task is a table of moves computed at construction
(``gym_control_loop = False``).

**Source.** Sugiyama (2015), *Statistical Reinforcement Learning*, §3.3.1. The book's
figure 3.5 is missing; link lengths, the obstacle and the object are our choice (see the
URDFs). Its graph has 1,605 nodes and 16 goal states; this one's sizes are ``n_states``
and ``goal_indices``.
"""

from __future__ import annotations

import math
import os
from collections import deque

import numpy as np

from statrl_drake.data import Episodes, as_action_indices
from statrl_drake.drake.plant import check_inertias, populate_plant
from statrl_drake.drake.registry import Replay, RobotTask, register_task
from statrl_drake.drake.scenario import Scenario, ScenarioError, load_scenario
from statrl_drake.features.base import as_state_batch
from statrl_drake.rollout import episode_params

__all__ = ["ARM_ACTIONS", "TwoJointArm"]

ARM_ACTIONS = ("shoulder+", "shoulder-", "elbow+", "elbow-")
_DELTAS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])


def _scenario_of(scenario) -> Scenario:
    """The task's scenario: a :class:`Scenario` with a ``grid`` section, a name in
    ``systems/`` or a path."""
    s = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if isinstance(scenario, Scenario):
        s.validate(s.origin)
    if s.grid is None:
        raise ScenarioError(f"{s.origin}: grid: the arm task needs one")
    return s


def _robot_diagram(scenario: Scenario):
    """A ``RobotDiagram`` (what the collision checker needs) of the scenario's models."""
    from pydrake.planning import RobotDiagramBuilder

    builder = RobotDiagramBuilder(time_step=0.0)
    populate_plant(builder.plant(), scenario, builder.parser())
    builder.plant().Finalize()
    check_inertias(builder.plant(), scenario.origin)
    return builder.Build()


@register_task("two_joint_arm")
class TwoJointArm(RobotTask):
    """The arm task of §3.3.1 (see the module docstring).

    Parameters
    ----------
    scenario:
        Name in ``systems/`` (default ``"two_joint_arm"``), a YAML path, or a
        :class:`~statrl_drake.drake.scenario.Scenario` with a ``grid`` section.

    Attributes
    ----------
    states_deg:
        ``(S, 2)`` joint angles of the states, degrees.
    next_index:
        ``(S, 4)`` index of the next state of each action (itself when refused).
    refused:
        ``(S, 4)`` bool: the move is refused.
    blocked_by_collision:
        ``(S, 4)`` bool: refused because of a collision (not because it leaves the grid).
    goal_indices:
        Indices of the goal states (the hand touches the object).
    start:
        Index of the start state ``A``.
    grid_shape, n_states, n_actions, gamma.
    """

    scenario_name = "two_joint_arm"
    discrete = True
    gym_control_loop = False
    """A table of moves computed at construction: nothing to step in a simulator."""
    reward_unavailable_reason = None
    """Its reward is a function of ``(s, a, s')``: :meth:`reward`."""

    def __init__(self, scenario: str | os.PathLike | Scenario | None = None) -> None:
        from pydrake.planning import SceneGraphCollisionChecker

        sc = _scenario_of(self.scenario_name if scenario is None else scenario)
        self.scenario = sc
        grid = sc.grid
        self.gamma = 0.9 if sc.gamma is None else float(sc.gamma)
        self.step_deg = float(grid.step_deg)
        joints = [j.joint for j in grid.joints]
        axes = []
        for joint in grid.joints:
            lo, hi = (float(v) for v in joint.range_deg)
            n = int(round((hi - lo) / self.step_deg)) + 1
            axes.append(lo + self.step_deg * np.arange(n))
        self.axes = axes
        self.grid_shape = (axes[0].size, axes[1].size)
        diagram = _robot_diagram(sc)
        plant = diagram.plant()
        try:
            arm = plant.GetModelInstanceByName(grid.model_instance)
            checker = SceneGraphCollisionChecker(
                model=diagram,
                robot_model_instances=[arm],
                edge_step_size=math.radians(float(grid.edge_step_deg)),
                env_collision_padding=0.0,
                self_collision_padding=0.0,
            )
            plant = checker.plant()
            touch = grid.touch
            obj = plant.GetBodyByName(touch.object_body)
            plant.GetBodyByName(touch.robot_body)
            self._joint_q = [plant.GetJointByName(j, arm).position_start() for j in joints]
        except RuntimeError as err:
            raise ScenarioError(f"{sc.origin}: grid: {err}") from err
        self._checker = checker
        for body_index in plant.GetBodyIndices(arm):
            checker.SetCollisionFilteredBetween(plant.get_body(body_index), obj, True)
        self._plant = plant
        self._nq = plant.num_positions()

        # 1. Collision-free grid points.
        g1, g2 = np.meshgrid(axes[0], axes[1], indexing="ij")
        grid_deg = np.stack([g1.ravel(), g2.ravel()], axis=1)
        free = np.array(checker.CheckConfigsCollisionFree(list(self._q(grid_deg))), dtype=bool)
        # 2. Free moves between grid neighbours (each undirected edge checked once).
        n1, n2 = self.grid_shape
        flat = np.arange(n1 * n2).reshape(n1, n2)
        pairs = [
            np.stack([flat[:-1, :].ravel(), flat[1:, :].ravel()], axis=1),
            np.stack([flat[:, :-1].ravel(), flat[:, 1:].ravel()], axis=1),
        ]
        pairs = np.concatenate(pairs)
        pairs = pairs[free[pairs[:, 0]] & free[pairs[:, 1]]]
        q_all = self._q(grid_deg)
        edges = [(q_all[a], q_all[b]) for a, b in pairs]
        edge_free = np.array(checker.CheckEdgesCollisionFree(edges), dtype=bool)
        ok = {(int(a), int(b)) for (a, b), f in zip(pairs, edge_free, strict=True) if f}
        # 3. Moves per grid point, then the component reachable from the start.
        if not free.any():
            raise ScenarioError(f"{sc.origin}: grid: no grid point is free of collisions")
        first_free = grid_deg[np.flatnonzero(free)[0]]
        start_deg = np.asarray(grid.start_deg if grid.start_deg else first_free, dtype=float)
        start_flat = self._flat_index(start_deg[None, :])[0]
        if start_flat < 0 or not free[start_flat]:
            raise ScenarioError(
                f"{sc.origin}: grid.start_deg: {start_deg.tolist()} is not a free grid point"
            )
        idx2 = np.stack(np.unravel_index(np.arange(n1 * n2), (n1, n2)), axis=1)
        nxt_flat = np.tile(np.arange(n1 * n2)[:, None], (1, 4))
        collision = np.zeros((n1 * n2, 4), dtype=bool)
        for a, d in enumerate(_DELTAS):
            tgt = idx2 + d
            inside = (tgt[:, 0] >= 0) & (tgt[:, 0] < n1) & (tgt[:, 1] >= 0) & (tgt[:, 1] < n2)
            tflat = np.where(inside, tgt[:, 0] * n2 + tgt[:, 1], -1)
            for k in np.flatnonzero(inside & free):
                t = int(tflat[k])
                if (min(k, t), max(k, t)) in ok:
                    nxt_flat[k, a] = t
                else:
                    collision[k, a] = True
        seen = {start_flat}
        queue = deque([start_flat])
        while queue:
            k = queue.popleft()
            for t in nxt_flat[k]:
                if int(t) not in seen:
                    seen.add(int(t))
                    queue.append(int(t))
        keep = np.array(sorted(seen))
        self._grid_to_state = np.full(n1 * n2, -1, dtype=np.int64)
        self._grid_to_state[keep] = np.arange(keep.size)
        self.states_deg = grid_deg[keep]
        self.n_states, self.n_actions = keep.size, 4
        self.n_free_grid_points = int(free.sum())
        self.n_grid_points = n1 * n2
        self.refused = nxt_flat[keep] == keep[:, None]
        self.blocked_by_collision = collision[keep]
        self.start = int(self._grid_to_state[start_flat])
        # 4. Goal states: the hand touches the object.
        self.goal_distance = self._touch_distances(self.states_deg, touch)
        goal = self.goal_distance <= float(touch.distance)
        if not goal.any():
            raise ScenarioError(
                f"{sc.origin}: grid.touch: no reachable state touches the object; move it or "
                "the obstacle"
            )
        self.goal_indices = np.flatnonzero(goal)
        nxt = self._grid_to_state[nxt_flat[keep]]
        nxt[goal] = np.arange(self.n_states)[goal][:, None]
        self.next_index = nxt
        self.rewards = (goal[nxt] & ~goal[:, None]).astype(float)
        self._goal = goal
        initial = (~goal).astype(float)
        self.initial = initial / initial.sum()

    # ------------------------------------------------------------- geometry
    def _q(self, deg: np.ndarray) -> np.ndarray:
        q = np.zeros((deg.shape[0], self._nq))
        for col, start in enumerate(self._joint_q):
            q[:, start] = np.radians(deg[:, col])
        return q

    def _flat_index(self, deg: np.ndarray) -> np.ndarray:
        n1, n2 = self.grid_shape
        i = np.rint((deg[:, 0] - self.axes[0][0]) / self.step_deg).astype(np.int64)
        j = np.rint((deg[:, 1] - self.axes[1][0]) / self.step_deg).astype(np.int64)
        on = (
            (i >= 0) & (i < n1) & (j >= 0) & (j < n2)
            & np.isclose(self.axes[0][0] + i * self.step_deg, deg[:, 0])
            & np.isclose(self.axes[1][0] + j * self.step_deg, deg[:, 1])
        )  # fmt: skip
        return np.where(on, i * n2 + j, -1)

    def _touch_distances(self, deg: np.ndarray, touch) -> np.ndarray:
        plant = self._plant
        ctx = self._checker.model().CreateDefaultContext()
        plant_ctx = plant.GetMyMutableContextFromRoot(ctx)
        ids_a = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(touch.robot_body))
        ids_b = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(touch.object_body))
        if not ids_a or not ids_b:
            raise ScenarioError(
                f"{self.scenario.origin}: grid.touch: robot_body and object_body need "
                "collision geometry"
            )
        out = np.empty(deg.shape[0])
        for k, q in enumerate(self._q(deg)):
            plant.SetPositions(plant_ctx, q)
            query = plant.get_geometry_query_input_port().Eval(plant_ctx)
            out[k] = min(
                query.ComputeSignedDistancePairClosestPoints(a, b).distance
                for a in ids_a
                for b in ids_b
            )
        return out

    def config_collision_free(self, deg: np.ndarray) -> np.ndarray:
        """Drake's verdict for joint angles ``(M, 2)`` in degrees (the object excluded)."""
        q = self._q(as_state_batch(deg, 2))
        return np.array(self._checker.CheckConfigsCollisionFree(list(q)), dtype=bool)

    def move_collision_free(self, deg_from: np.ndarray, deg_to: np.ndarray) -> bool:
        """Drake's verdict on the swept straight-line motion between two configurations."""
        q = self._q(np.array([deg_from, deg_to], dtype=float))
        return bool(self._checker.CheckEdgeCollisionFree(q[0], q[1]))

    # ------------------------------------------------------------ the task
    def state_index(self, states: np.ndarray) -> np.ndarray:
        """Indices of states given as joint angles ``(M, 2)`` degrees; error if not states."""
        s = as_state_batch(states, 2)
        flat = self._flat_index(s)
        idx = np.where(flat >= 0, self._grid_to_state[np.maximum(flat, 0)], -1)
        if np.any(idx < 0):
            bad = s[np.flatnonzero(idx < 0)[0]].tolist()
            raise ValueError(f"{bad} is not a reachable state of the arm task")
        return idx

    def coordinates_of(self, states: np.ndarray) -> np.ndarray:
        """Joint angles in grid steps (degrees / ``step_deg``), for kernels (``(M, 2)``)."""
        return as_state_batch(states, 2) / self.step_deg

    @property
    def goal_states(self) -> np.ndarray:
        return self.states_deg[self.goal_indices]

    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Next states (degrees) and rewards of a batch of moves."""
        idx = self.state_index(states)
        a = as_action_indices(actions, idx.size, 4)
        nxt = self.next_index[idx, a]
        return self.states_deg[nxt], self.rewards[idx, a]

    def value_iteration(self, tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
        """Exact ``V*`` and ``Q*`` ``(S,), (S, 4)`` of the deterministic task."""
        v = np.zeros(self.n_states)
        while True:
            q = self.rewards + self.gamma * v[self.next_index]
            v_new = q.max(axis=1)
            if np.max(np.abs(v_new - v)) <= tol:
                return v_new, q
            v = v_new

    def optimal_action_mask(self, tol: float = 1e-9) -> np.ndarray:
        _, q = self.value_iteration()
        return q >= q.max(axis=1, keepdims=True) - tol

    def run_episodes(
        self, policy, n_episodes, horizon, rng, *, initial_states, param_sampler
    ) -> Episodes:
        """``n_episodes`` of ``horizon`` moves, batched (states in degrees).

        ``initial_states`` (joint angles in degrees, ``(2,)`` or ``(n_episodes, 2)``, each
        snapped to its grid cell) replace the start distribution; ``param_sampler`` draws a
        parameter vector per episode (before the moves), which the policy acts with through
        ``sample_with_params``, recorded as ``policy_params``.
        """
        n, t_max = n_episodes, horizon
        idx = np.empty((n, t_max + 1), dtype=np.int64)
        if initial_states is None:
            idx[:, 0] = rng.choice(self.n_states, size=n, p=self.initial)
        else:
            s0 = np.asarray(initial_states, dtype=float).reshape(-1, 2)
            idx[:, 0] = np.broadcast_to(self.state_index(s0), (n,))
        thetas = episode_params(policy, param_sampler, n, rng)
        actions = np.empty((n, t_max), dtype=np.int64)
        for t in range(t_max):
            s = self.states_deg[idx[:, t]]
            a = policy.sample(s, rng) if thetas is None else policy.sample_with_params(s, thetas)
            actions[:, t] = as_action_indices(a, n, 4, "policy.sample")
            idx[:, t + 1] = self.next_index[idx[:, t], actions[:, t]]
        rewards = self.rewards[idx[:, :-1], actions]
        return Episodes(self.states_deg[idx], actions, rewards, n_actions=4, policy_params=thetas)

    def greedy_paths(self, greedy: np.ndarray, max_steps: int = 200) -> np.ndarray:
        """Steps to a goal from every state under the table ``greedy (S,)``; -1 if never."""
        cur = np.arange(self.n_states)
        steps = np.where(self._goal, 0, -1)
        for t in range(1, max_steps + 1):
            cur = self.next_index[cur, greedy[cur]]
            hit = (steps < 0) & self._goal[cur]
            steps[hit] = t
        return steps

    def path(self, greedy: np.ndarray, start: int | None = None, max_steps: int = 200):
        """The state indices visited from ``start`` (default ``A``) under ``greedy``."""
        k = self.start if start is None else int(start)
        out = [k]
        for _ in range(max_steps):
            if self._goal[k]:
                break
            k = int(self.next_index[k, greedy[k]])
            out.append(k)
        return np.asarray(out)

    # ------------------------------------------------------------ the Env protocol
    @property
    def state_dim(self) -> int:
        return 2

    observation_dim = state_dim
    action_dim = 1

    @property
    def horizon(self) -> int:
        return int(self.scenario.horizon)

    @property
    def control_period(self) -> float:
        return float(self.scenario.control_period)

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 2)`` start states (degrees), uniform over the non-goal states."""
        return self.states_deg[rng.choice(self.n_states, size=int(n), p=self.initial)]

    def reward(self, states, actions, next_states) -> np.ndarray:
        """``r(s, a, s')``: 1 for a move from a non-goal state into a goal state, else 0."""
        idx, nxt = self.state_index(states), self.state_index(next_states)
        return (self._goal[nxt] & ~self._goal[idx]).astype(float)

    # ------------------------------------------------------------ recording
    def replay(self, policy, seed: int = 0, horizon=None, params=None, frame_period=None):
        """One episode of ``policy`` from the start ``A`` (``np.random.default_rng(seed)``)
        as a :class:`~statrl_drake.drake.registry.Replay` of its joint angles."""
        if params is not None:
            import copy

            policy = copy.deepcopy(policy)
            policy.params = np.asarray(params, dtype=float)
        horizon = self.horizon if horizon is None else int(horizon)
        start = self.states_deg[self.start][None, :]
        episode = self.rollout(
            policy, 1, horizon, np.random.default_rng(seed), initial_states=start
        )
        return self.replay_of(episode.states[0])

    def replay_of(self, states_deg: np.ndarray, period: float = 0.1) -> Replay:
        """The :class:`~statrl_drake.drake.registry.Replay` of joint angles ``(K, 2)``
        degrees, one per ``period``, in Meshcat's 2-D view of the arm's plane."""
        q = self._q(as_state_batch(states_deg, 2))

        def view(meshcat) -> None:
            meshcat.Set2dRenderMode(xmin=-1.1, xmax=1.1, ymin=-0.7, ymax=1.1)

        return Replay(period * np.arange(q.shape[0]), q, self.scenario, 0.1, view=view)

    def record(self, states_deg: np.ndarray, path: str | os.PathLike, period: float = 0.1):
        """A Meshcat HTML replay of a sequence of joint angles ``(K, 2)`` degrees."""
        from statrl_drake.drake.meshcat import save_replay

        return save_replay(self.replay_of(states_deg, period), path)

    def __repr__(self) -> str:
        return (
            f"TwoJointArm(states={self.n_states}, goals={self.goal_indices.size}, "
            f"grid={self.grid_shape})"
        )
