"""What every check of a scenario shares: its error, its size bounds, its enumerations and
the small value checks (a finite number, a positive one, the failure that names the field).

Sizes are bounded so that no file can ask for an endless episode or an unbounded allocation.
"""

import math
import typing

__all__ = [
    "ACTION_KINDS",
    "INTERPOLATIONS",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_GRID_POINTS",
    "MAX_HORIZON",
    "MAX_STEPS_PER_PERIOD",
    "OBSTACLE_SHAPES",
    "PD_DAMPINGS",
    "PLANT_KINDS",
    "QUANTITIES",
    "UNITS",
    "WRAPS",
    "ScenarioError",
    "fail",
    "finite",
    "positive",
]

MAX_FILE_BYTES = 1 << 20
"""The largest scenario file read (1 MiB; the book's are under 5 kB)."""
MAX_DEPTH = 64
"""The deepest nesting of mappings and lists a scenario file may have (the schema's is 8)."""
MAX_HORIZON = 100_000
"""The longest episode a scenario may ask for, in control steps (the book's longest is 300;
at the rollout engine's speed 100,000 steps of the humanoid take minutes, not weeks)."""
MAX_STEPS_PER_PERIOD = 1_000_000
"""The most simulator steps a control period may take: ``limits.max_steps_per_period`` and,
for a discrete plant, ``control_period / plant.time_step`` are bounded by it."""
MAX_GRID_POINTS = 1_000_000
"""The most joint-angle grid points of a ``grid`` task (the book's arm has 2,145)."""

QUANTITIES = ("position", "velocity")
WRAPS = ("none", "zero_to_two_pi", "minus_pi_to_pi")
UNITS = ("rad", "deg", "m")
PLANT_KINDS = ("multibody", "mountain_car")
PD_DAMPINGS = ("controller", "joint")
ACTION_KINDS = ("discrete", "box")
OBSTACLE_SHAPES = ("box", "cylinder")
INTERPOLATIONS = ("book", "continuous")


class ScenarioError(ValueError):
    """A scenario file or object is invalid; the message names the file and the field."""


def fail(origin: str, where: str, message: str) -> typing.NoReturn:
    """Raise the :class:`ScenarioError` of field ``where`` of the scenario ``origin``."""
    raise ScenarioError(f"{origin}: {where}: {message}")


def finite(x: float) -> bool:
    """Whether ``x`` is a finite int or float (a string or ``None`` is not)."""
    return isinstance(x, (int, float)) and math.isfinite(x)


def positive(origin: str, where: str, value, upper: float = math.inf) -> None:
    """Fail unless ``value`` is a finite number in ``(0, upper]``."""
    if not (finite(value) and 0 < value <= upper):
        bound = "" if upper == math.inf else f" and at most {upper:g}"
        fail(origin, where, f"must be a positive number{bound}, got {value!r}")
