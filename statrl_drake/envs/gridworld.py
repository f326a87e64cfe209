"""The two-room grid world of book §3.2.1 (figs. 3.1-3.4), rebuilt from the text.

The figures are missing; :func:`two_room_grid` documents how the layout was chosen.
"""

from __future__ import annotations

from statrl_drake.envs.maze import GridMaze

__all__ = ["TWO_ROOM_LAYOUT", "TWO_ROOM_GOAL", "two_room_grid"]


def _layout() -> tuple[str, ...]:
    rows = []
    for y in range(1, 18):
        cells = []
        for x in range(1, 21):
            if (x, y) == TWO_ROOM_GOAL:
                cells.append("G")
            elif x == 11 and y <= 14:
                cells.append("#")
            else:
                cells.append(".")
        rows.append("".join(cells))
    return tuple(rows)


TWO_ROOM_GOAL = (13, 5)
"""The goal cell ``(x, y)``: column 13, row 5 (rows counted from 1 at the top)."""

TWO_ROOM_LAYOUT = _layout()
"""20 columns by 17 rows, top row first: ``.`` free, ``#`` the partition, ``G`` the goal."""


def two_room_grid(gamma: float = 0.9) -> GridMaze:
    """The grid world of §3.2.1: two rooms, one goal, 326 states, 4 deterministic moves.

    Layout (``x`` = column 1..20 west to east, ``y`` = row 1..17 north to south)::

        x:  1 ........ 10 [11] 12 13 ...... 20
        y = 1..14:  left room | partition | right room (goal at x = 13, y = 5)
        y = 15..17: the opening under the partition joins the rooms

    Derivation. The text fixes: 326 states, two rooms split by a partition, one goal, four
    moves (up, down, left, right), moves into walls disallowed, reward +1 for reaching the
    goal, gamma = 0.9. The caption of fig. 3.4 says the OGK policy errs at ``x = 10,
    y = 2, ..., 9``: those must be free cells beside the partition, so the partition is
    column 11 and ``x = 10`` is the left room's column along it. A 20 x 17 grid whose
    column 11 is wall in rows 1-14 and open in rows 15-17 has ``340 - 14 = 326`` free cells.
    The errors are where Euclidean closeness to the goal disagrees most with the distance
    along the maze, i.e. the cells across the wall from the goal, so the goal sits in the
    right room near the partition, level with the middle of the band ``y = 2..9``:
    ``(13, 5)``. From ``(10, 5)`` it is 3 cells away in a straight line and 23 moves
    through the opening.

    Dynamics are :class:`~statrl_drake.envs.maze.GridMaze`'s: a move into the partition or
    off the grid is refused (the agent stays where it is, reward 0); the goal is absorbing
    with reward 0 after it is entered, so ``V*(s) = gamma^(d(s) - 1)`` for a state ``d(s)``
    moves from the goal and ``V*(goal) = 0``. States are labelled column by column;
    ``coordinates`` holds ``(x, y)``.
    """
    return GridMaze(TWO_ROOM_LAYOUT, gamma=gamma, name="TwoRoomGrid")
