"""Figure 1.8: the value of every state of the ch. 1 maze, ``0.9 ** (steps to the goal)``.

Book §1.1. The maze (21 states, actions N/S/E/W, reward +1 on entering the goal 17 from 12
or 18) is rebuilt from the text in :func:`statrl_drake.envs.book_maze`; its docstring gives
the layout and how it was derived. One trial

1. solves the maze by value iteration and converts ``V*`` to the book's convention (the
   reward discounted once per step taken to reach the goal, 1 at the goal itself);
2. compares that with the closed form ``0.9 ** d(s)``, ``d`` the breadth-first distance;
3. rolls out, from every state, a policy that picks uniformly among the optimal actions
   (the trial's seed drives these picks) and checks every episode takes a shortest path
   and earns the discounted return value iteration predicts.

Value iteration is deterministic, so trials differ only in step 3. Expect
``max_abs_value_error`` around 1e-16.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass, replace

import numpy as np

from statrl_drake.envs import MAZE_ACTIONS, GridMaze, book_maze
from statrl_drake.policies import TabularPolicy

NAME = "fig1_8"
REPRODUCES = "Figure 1.8: values of the 21 maze states, 0.9^(steps to the goal)"


@dataclass
class Config:
    """Settings of the figure-1.8 check (defaults: the book's maze)."""

    n_trials: int = 1
    """Trials; each reruns the rollout check with its own seed."""
    gamma: float = 0.9
    """Discount factor (§1.1: 0.9)."""
    tol: float = 1e-13
    """Value-iteration stopping tolerance on the largest change of V."""
    episodes_per_state: int = 50
    """Rollouts of the optimal policy (random among ties) from each start state."""
    horizon: int = 20
    """Steps per rollout; must exceed the longest shortest path (12)."""

    def quick(self) -> Config:
        """A seconds-long version: fewer rollouts."""
        return replace(self, n_trials=1, episodes_per_state=3)


def _tie_breaking_optimal_policy(maze: GridMaze) -> TabularPolicy:
    """Uniform over the optimal actions of each state (every action at the goal)."""
    mask = maze.optimal_action_mask().astype(float)
    return TabularPolicy(mask / mask.sum(axis=1, keepdims=True))


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Value iteration vs the closed form, and shortest-path rollouts (module docstring)."""
    maze = book_maze(config.gamma)
    steps = maze.steps_to_goal()
    v_star, _, n_iter = maze.value_iteration(tol=config.tol)
    values = maze.book_values(tol=config.tol)
    closed_form = config.gamma**steps
    mask = maze.optimal_action_mask()

    starts = np.repeat(maze.state_labels, config.episodes_per_state)
    episodes = maze.rollout(
        _tie_breaking_optimal_policy(maze),
        starts.size,
        config.horizon,
        np.random.default_rng(seed),
        initial_states=starts,
    )
    goal_reached = np.asarray(episodes.states[:, :, 0] == maze.goal)
    arrival = np.where(goal_reached.any(axis=1), np.argmax(goal_reached, axis=1), -1)
    expected_arrival = np.repeat(steps, config.episodes_per_state)
    returns = episodes.returns(config.gamma)
    return {
        "values": values,
        "steps_to_goal": steps,
        "v_star": v_star,
        "n_iter": n_iter,
        "max_abs_value_error": float(np.max(np.abs(values - closed_form))),
        "optimal_actions": mask,
        "rollouts_all_shortest": bool(np.all(arrival == expected_arrival)),
        "rollout_max_abs_return_error": float(
            np.max(np.abs(returns - np.repeat(v_star, config.episodes_per_state)))
        ),
        "n_rollouts": int(starts.size),
    }


def summarize(config: Config, trials: list[dict]) -> dict:
    """The values of fig. 1.8 and the worst errors over all trials."""
    first = trials[0]
    values = [float(v) for v in first["values"]]
    return {
        "max_abs_value_error": max(float(t["max_abs_value_error"]) for t in trials),
        "values": values,
        "values_by_state": {str(k + 1): v for k, v in enumerate(values)},
        "steps_to_goal": [int(d) for d in first["steps_to_goal"]],
        "value_iteration_sweeps": int(first["n_iter"]),
        "n_optimal_actions": [int(sum(row)) for row in first["optimal_actions"]],
        "rollouts_all_shortest": all(bool(t["rollouts_all_shortest"]) for t in trials),
        "rollout_max_abs_return_error": max(
            float(t["rollout_max_abs_return_error"]) for t in trials
        ),
        "n_rollouts": sum(int(t["n_rollouts"]) for t in trials),
    }


_ARROWS = {"N": (0.0, -1.0), "S": (0.0, 1.0), "E": (1.0, 0.0), "W": (-1.0, 0.0)}


def plot(
    config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path
) -> list[pathlib.Path]:
    """The maze as in fig. 1.8: obstacles, each state's label and value, optimal moves."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    maze = book_maze(config.gamma)
    values = np.asarray(summary["values"])
    mask = np.asarray(trials[0]["optimal_actions"], dtype=bool)
    n_rows, n_cols = maze.shape
    fig = Figure(figsize=(1.3 * n_cols + 0.6, 1.3 * n_rows + 0.8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for r in range(n_rows):
        for c in range(n_cols):
            label = maze.label_at(r, c)
            if label is None:
                ax.add_patch(Rectangle((c, r), 1, 1, facecolor="0.25", edgecolor="0.25"))
                continue
            is_goal = label == maze.goal
            face = "#ffd966" if is_goal else "white"
            ax.add_patch(Rectangle((c, r), 1, 1, facecolor=face, edgecolor="0.6", lw=0.8))
            ax.text(c + 0.07, r + 0.1, str(label), fontsize=8, color="0.35", va="top")
            ax.text(
                c + 0.5,
                r + 0.58,
                f"{values[label - 1]:.3f}",
                ha="center",
                va="center",
                fontsize=11,
                weight="bold" if is_goal else "normal",
            )
            if is_goal:
                ax.text(c + 0.5, r + 0.28, "goal", ha="center", va="center", fontsize=8)
                continue
            for a, name in enumerate(MAZE_ACTIONS):
                if mask[label - 1, a]:
                    dx, dy = _ARROWS[name]
                    ax.annotate(
                        "",
                        xy=(c + 0.5 + 0.45 * dx, r + 0.58 + 0.38 * dy),
                        xytext=(c + 0.5 + 0.27 * dx, r + 0.58 + 0.2 * dy),
                        arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 1.2},
                    )
    ax.add_patch(Rectangle((0, 0), n_cols, n_rows, fill=False, edgecolor="black", lw=2.5))
    ax.set_xlim(-0.05, n_cols + 0.05)
    ax.set_ylim(n_rows + 0.05, -0.05)  # row 0 (north) at the top
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(
        f"Values 0.9^(steps to goal), gamma = {config.gamma:g}\n"
        f"max |VI - closed form| = {summary['max_abs_value_error']:.1e}; arrows: optimal moves",
        fontsize=9,
    )
    fig.tight_layout()
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "fig1_8.png"
    fig.savefig(path, dpi=120)
    return [path]
