"""The brush agent of book §7.4.2: footprints, state features, actions and reward, batched.

Footprint (Figure 7.5(b), 7.7). A tip ``Q`` and a circle of centre ``C`` and radius ``r``;
the drawn footprint is their convex hull, a drop. The heading direction is the direction
from the tip to the centre (the tip trails behind the belly of a brush pulled along the
stroke, our reading of Figure 7.6); the tip lies ``TIP_RATIO * r`` from ``C``.

State ``s = (omega, phi, d, kappa1, kappa2, l)`` (§7.4.2.1), measured at ``P``, the point of
the medial axis nearest to ``C``:

- ``omega``: angle of the last move's velocity relative to the axis tangent at ``P``;
- ``phi``: heading relative to the axis tangent at ``P``;
- ``d = +-delta / r`` clipped to ``[-2, 2]``, positive when ``C`` is left of the axis
  (screen-left when facing along the stroke);
- ``kappa1`` at ``P`` and ``kappa2`` at the axis point one move ahead (arc length
  ``s(P) + r/3``), where the next nearest point falls when the brush follows the axis
  (the book's ``P_{t+1}`` is not known before the move);
- ``l = 1`` if at least :data:`NEW_AREA` of the leading half of the new circle's rim (16
  points facing the direction of the move) lies outside every earlier circle of the stroke,
  else 0 (moved into a covered region). The rim rather than the area is our choice: where
  a stroke tapers, each new circle is smaller than the last and a forward move adds little
  area, but its leading edge still advances onto bare paper; a backward move's does not.

Actions (§7.4.2.2). Action 1 ``a`` is the turning angle relative to the axis tangent at
``P``: the centre moves by ``r/3`` in direction ``theta(P) + a``. Actions 2 (radius) and 3
(heading) are then set geometrically at the new centre ``C'`` (nearest axis point ``P'``):

- upright: ``r'`` is the distance from ``C'`` to the boundary (the circle touches both sides
  when ``C'`` is on the axis, the nearer one otherwise); the tip is put on the medial axis,
  behind ``C'``, at distance ``TIP_RATIO * r'``;
- oblique: the circle touches the right boundary, ``r' = w_R(P') + delta'`` (capped so it
  stays inside the left one), and the tip touches the left boundary, behind ``C'``, at
  distance ``TIP_RATIO * r'``.

Because Action 2 fits the circle to the boundary, the circle itself never crosses it; the
book's "over the boundary" test ``|d| > 1`` then marks a centre further from the axis than
the radius (in a band of half-width ``w``: more than ``w/2`` off the axis in the upright
style).

Blocked move: if ``C'`` is outside the shape, ``r' < R_MIN``, or the tip cannot be placed
(no axis/boundary point at that distance behind), the footprint stays as it was.

Reward (§7.4.2.3), for the move ``f_t -> f_{t+1}``: 0 if blocked or ``l_{t+1} = 0``, else a
bounded reading of the book's quotient::

    q = (2 + |kappa1| + |kappa2|) / (E_location + E_posture),

with the book's ``E_location`` (``tau1 |omega| + tau2 |d|``, plus ``5 tau2`` when
``|d| > 1``) and ``E_posture = (Delta omega + Delta phi + Delta d) / 3`` (normalised squared
changes, 1 when a quantity stays exactly 0). All quantities are those of the footprint the
move produces, the changes are from the previous footprint. ``tau1 = tau2 = 0.5``
(upright), ``tau1 = 0.1, tau2 = 0.9`` (oblique).

The printed ``q`` is unbounded (it grows without limit as both energies vanish), while
§7.4.3 states that the maximum immediate reward is +1 (the upper limit of Figure 7.9). Two
readings (``reward``):

- ``"graded"`` (the default): ``r = q / (1 + q) = gain / (gain + E)``. It is below 1 for
  every move and tends to 1 only as ``E -> 0``, so +1 is the supremum the book describes
  (``E`` is never 0: ``E_location = 0`` needs ``omega = d = 0``, and then ``Delta omega =
  Delta d = 1``); it is increasing in ``q``, so it orders moves exactly as the book's
  quotient does. ``q / (1 + q)`` is the simplest such map without a new constant.
- ``"capped"``: ``r = min(1, q)``. Since the gain is at least 2, every move with ``E <= 2``
  earns exactly 1, i.e. every unblocked move inside the band that does not turn sharply
  (``E`` exceeds 2 only over the boundary or at large ``|omega|``): following the axis
  already earns the limit, and nothing between good and merely acceptable moves is
  rewarded.

Measured on the first three evaluation shapes (upright, 32 moves, upper limit 27.50): the
initial policy's mean action (follow the axis) scores 27.50 capped and 23.50 graded; DP
(:mod:`.dp`) scores 27.50 capped at every number of candidates, and 21.9, 24.2, 25.1 graded
at 5, 20, 60 candidates. Only the graded reading leaves room for the learning curve of
Figure 7.9 to rise towards the limit and for DP to improve with its candidates (Figure
7.10), which is why it is the default.

Ends of a stroke: the medial axis is extended by straight segments beyond both ends, so a
tip behind the start point exists; a stroke is finished once ``s(P')`` is within ``r'/3`` of
the end point.

Everything here is vectorised over a batch of agents, each on its own shape of a
:class:`ShapeBank`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from statrl_drake.sumie.shapes import StrokeShape, sample_bilinear

__all__ = [
    "STYLES",
    "TAU",
    "TIP_RATIO",
    "R_MIN",
    "NEW_AREA",
    "REWARDS",
    "DEFAULT_REWARD",
    "bounded",
    "ShapeBank",
    "BrushState",
    "start_state",
    "start_valid",
    "features",
    "step",
    "posture_change",
    "location_energy",
    "reward_of",
]

STYLES = ("upright", "oblique")
TAU = {"upright": (0.5, 0.5), "oblique": (0.1, 0.9)}
"""``(tau1, tau2)`` of ``E_location`` per brush style (§7.4.2.3)."""
TIP_RATIO = 1.8
"""Distance from the circle's centre to the tip, in radii (a brush tuft's usual shape)."""
R_MIN = 1.0
"""Smallest footprint radius in px; a move that would need a smaller one is blocked."""
NEW_AREA = 0.25
"""Fraction of the new circle's leading rim that must be uncovered for ``l = 1``."""
REWARDS = ("graded", "capped")
"""Readings of the book's unbounded reward quotient as a reward of at most 1."""
DEFAULT_REWARD = "graded"
STATE_DIM = 6
_EXTENSION = 80
"""Length in px of the straight extensions of the axis beyond both ends."""
_WINDOW = 40
"""Axis samples searched on either side of the previous nearest point."""
_BEHIND = 72
"""Samples searched behind the nearest point for the tip."""

# Rim angles of the leading half-circle, relative to the direction of the move.
RIM = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 16)


def wrap_angle(angle):
    """Angles into ``(-pi, pi]``."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def _extend(points: np.ndarray, length: int) -> np.ndarray:
    """Straight extensions of ``length`` px (1 px apart) before the first and after the last
    point, along the end tangents."""
    t0 = points[min(4, len(points) - 1)] - points[0]
    t1 = points[-1] - points[max(len(points) - 5, 0)]
    t0 /= max(np.linalg.norm(t0), 1e-9)
    t1 /= max(np.linalg.norm(t1), 1e-9)
    steps = np.arange(length, 0, -1, dtype=float)[:, None]
    before = points[0] - steps * t0
    after = points[-1] + steps[::-1] * t1
    return np.concatenate([before, points, after])


@dataclass(frozen=True)
class ShapeBank:
    """Shapes stacked into padded arrays for batched geometry.

    Each axis is extended by :data:`_EXTENSION` px at both ends and padded to a common length
    with far-away points (never nearest). Arc length ``arc`` is 0 at the start point.
    """

    shapes: tuple
    axis: np.ndarray  # (K, M, 2)
    arc: np.ndarray  # (K, M)
    theta: np.ndarray  # (K, M) tangent angle (image frame)
    kappa: np.ndarray  # (K, M) the book's feature
    left_width: np.ndarray  # (K, M)
    right_width: np.ndarray  # (K, M)
    left_edge: np.ndarray  # (K, M, 2) the left boundary, axis + left_width * normal
    length: np.ndarray  # (K,)
    sdf: np.ndarray  # (K, H, W)

    @classmethod
    def of(cls, shapes) -> ShapeBank:
        shapes = tuple(shapes)
        if not shapes or not all(isinstance(s, StrokeShape) for s in shapes):
            raise ValueError("ShapeBank needs a non-empty sequence of StrokeShape")
        h = max(s.size[0] for s in shapes)
        w = max(s.size[1] for s in shapes)
        m = max(s.axis.shape[0] for s in shapes) + 2 * _EXTENSION
        k = len(shapes)
        axis = np.full((k, m, 2), 1e6)
        arc = np.full((k, m), 1e6)
        theta = np.zeros((k, m))
        kappa = np.zeros((k, m))
        lw = np.zeros((k, m))
        rw = np.zeros((k, m))
        sdf = np.full((k, h, w), -1e3, np.float32)
        for i, s in enumerate(shapes):
            ext = _extend(s.axis, _EXTENSION)
            n = ext.shape[0]
            axis[i, :n] = ext
            arc[i, :n] = np.arange(n) - _EXTENSION
            d = np.gradient(ext, axis=0)
            theta[i, :n] = np.arctan2(d[:, 1], d[:, 0])
            pad = (_EXTENSION, _EXTENSION)
            kappa[i, :n] = np.pad(s.kappa, pad, mode="constant")
            lw[i, :n] = np.pad(s.left_width, pad, mode="edge")
            rw[i, :n] = np.pad(s.right_width, pad, mode="edge")
            # Padding: the last real values continue so interpolation never sees zeros.
            theta[i, n:] = theta[i, n - 1]
            lw[i, n:], rw[i, n:] = lw[i, n - 1], rw[i, n - 1]
            sdf[i, : s.size[0], : s.size[1]] = s.signed_distance
        normal = np.stack([np.sin(theta), -np.cos(theta)], -1)
        left_edge = axis + lw[..., None] * normal
        length = np.array([s.length for s in shapes])
        return cls(shapes, axis, arc, theta, kappa, lw, rw, left_edge, length, sdf)

    def __len__(self) -> int:
        return len(self.shapes)

    def start_points(self, k: np.ndarray) -> np.ndarray:
        return np.stack([self.shapes[i].axis[0] for i in np.atleast_1d(k)])

    def nearest(self, k: np.ndarray, xy: np.ndarray, near: np.ndarray | None = None):
        """Nearest axis point of each agent: ``(index, arc s, tangent theta, offset delta)``.

        ``delta`` is the signed distance from the axis (positive: left of it). With ``near``
        (an index per agent, e.g. the previous nearest point) only the :data:`_WINDOW`
        samples on either side are searched: a move is at most a few pixels, and the
        local search keeps the brush on its own branch where a curved axis comes back
        near itself.
        """
        if near is None:
            cand = self.axis[k]
            offset = np.zeros(k.shape[0], np.intp)
        else:
            lo = np.clip(near - _WINDOW, 0, self.axis.shape[1] - 2 * _WINDOW - 1)
            offset = lo
            j = lo[:, None] + np.arange(2 * _WINDOW + 1)[None, :]
            cand = self.axis[k[:, None], j]
        diff = cand - xy[:, None, :]
        i = np.argmin(np.einsum("nmj,nmj->nm", diff, diff), axis=1) + offset
        a = self.axis[k, i]
        th = self.theta[k, i]
        t = np.stack([np.cos(th), np.sin(th)], 1)
        rel = xy - a
        along = np.einsum("nj,nj->n", rel, t)
        delta = rel[:, 0] * t[:, 1] - rel[:, 1] * t[:, 0]
        return i, self.arc[k, i] + along, th, delta

    def at_arc(self, k: np.ndarray, values: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Linear interpolation of a per-axis-point array at arc lengths ``s``."""
        j = np.clip(s + _EXTENSION, 0, values.shape[1] - 1.000001)
        j0 = np.floor(j).astype(np.intp)
        f = j - j0
        return values[k, j0] * (1 - f) + values[k, j0 + 1] * f

    def signed_distance(self, k: np.ndarray, xy: np.ndarray) -> np.ndarray:
        return sample_bilinear(self.sdf, np.concatenate([xy, k[:, None].astype(float)], 1))

    def point_behind(
        self, k: np.ndarray, curve: np.ndarray, xy: np.ndarray, index: np.ndarray, dist
    ):
        """On ``curve (K, M, 2)``, the point at Euclidean distance ``dist`` from ``xy`` found
        walking back from ``index`` (at most :data:`_BEHIND` samples): ``(point (n, 2),
        found (n,))``."""
        lo = np.clip(index - _BEHIND, 0, curve.shape[1] - _BEHIND - 1)
        j = lo[:, None] + np.arange(_BEHIND + 1)[None, :]
        c = curve[k[:, None], j]
        dx = c[:, :, 0] - xy[:, 0, None]
        dy = c[:, :, 1] - xy[:, 1, None]
        r = np.sqrt(dx * dx + dy * dy)
        m = c.shape[1]
        ok = (r >= dist[:, None]) & (j <= index[:, None])
        found = ok.any(axis=1)
        last = m - 1 - np.argmax(ok[:, ::-1], axis=1)  # the last such index before P
        last = np.where(found, last, 0)
        nxt = np.minimum(last + 1, m - 1)
        rows = np.arange(k.shape[0])
        r0, r1 = r[rows, last], r[rows, nxt]
        denom = np.where(np.abs(r0 - r1) > 1e-12, r0 - r1, 1.0)
        f = np.clip((r0 - dist) / denom, 0.0, 1.0)
        p = c[rows, last] * (1 - f)[:, None] + c[rows, nxt] * f[:, None]
        # Found only if the crossing is not at the window's first sample (it may lie beyond).
        return p, found & (r0 < 1e5) & ((last > 0) | (lo == 0))


@dataclass
class BrushState:
    """The batch of brush agents: footprints, where they are on the axis, and each
    stroke's circles (for the coverage label)."""

    shape: np.ndarray  # (n,) int, index into the bank
    centre: np.ndarray  # (n, 2)
    radius: np.ndarray  # (n,)
    heading: np.ndarray  # (n,) angle of Q -> C
    tip: np.ndarray  # (n, 2)
    velocity_angle: np.ndarray  # (n,) direction of the last move (image frame)
    near: np.ndarray  # (n,) int, axis sample of P
    arc: np.ndarray  # (n,) arc length of P
    axis_angle: np.ndarray  # (n,) tangent angle at P
    delta: np.ndarray  # (n,) signed offset of C from the axis
    label: np.ndarray  # (n,) l of the move that produced the footprint
    circles: np.ndarray  # (n, cap, 3) centre x, y, radius of the stroke's footprints (a ring)
    n_circles: np.ndarray  # (n,) int
    steps: np.ndarray  # (n,) int, moves since the stroke began

    def copy(self) -> BrushState:
        return BrushState(**{k: np.array(v, copy=True) for k, v in self.__dict__.items()})

    def select(self, rows) -> BrushState:
        return BrushState(**{k: np.array(v[rows], copy=True) for k, v in self.__dict__.items()})

    def assign(self, rows, other: BrushState) -> None:
        for key, value in other.__dict__.items():
            getattr(self, key)[rows] = value


def start_state(bank: ShapeBank, shape_index, style: str, capacity: int = 64) -> BrushState:
    """Footprints at the start points, moving along the axis (``omega = 0``), with the radius
    and tip Actions 2 and 3 give there; ``capacity`` circles are remembered for the
    coverage label (a ring: the oldest are forgotten first)."""
    check_style(style)
    k = np.atleast_1d(np.asarray(shape_index, dtype=np.intp))
    n = k.shape[0]
    c = bank.start_points(k)
    idx, s, th, delta = bank.nearest(k, c)
    r, tip, ok = posture(bank, k, c, idx, delta, style)
    if not np.all(ok):
        raise ValueError(f"no valid footprint at the start point of shapes {k[~ok].tolist()}")
    heading = np.arctan2(c[:, 1] - tip[:, 1], c[:, 0] - tip[:, 0])
    circles = np.zeros((n, int(capacity), 3))
    circles[:, 0, :2], circles[:, 0, 2] = c, r
    return BrushState(
        shape=k,
        centre=c,
        radius=r,
        heading=heading,
        tip=tip,
        velocity_angle=th.copy(),
        near=idx,
        arc=s,
        axis_angle=th,
        delta=delta,
        label=np.ones(n),
        circles=circles,
        n_circles=np.ones(n, np.intp),
        steps=np.zeros(n, np.intp),
    )


def start_valid(bank: ShapeBank, style: str) -> np.ndarray:
    """Which shapes of the bank admit a footprint at their start point ``(K,)`` bool."""
    check_style(style)
    k = np.arange(len(bank))
    c = bank.start_points(k)
    idx, _, _, delta = bank.nearest(k, c)
    return posture(bank, k, c, idx, delta, style)[2]


def check_style(style: str) -> None:
    """Raise ``ValueError`` unless ``style`` is one of :data:`STYLES`."""
    if style not in STYLES:
        raise ValueError(f"style must be one of {STYLES}, got {style!r}")


def relative_offset(delta, r):
    """The offset ``delta`` in units of the radius ``r``, clipped to ``[-2, 2]``."""
    return np.clip(delta / np.maximum(r, 1e-9), -2.0, 2.0)


def posture(bank, k, c, index, delta, style):
    """Actions 2 and 3 at centre ``c``: ``(radius, tip, valid)``."""
    inside = bank.signed_distance(k, c)
    if style == "upright":
        r = inside
        tip, ok = bank.point_behind(k, bank.axis, c, index, TIP_RATIO * np.maximum(r, 0))
    else:
        wl = bank.left_width[k, index]
        wr = bank.right_width[k, index]
        r = np.minimum(wr + delta, wl - delta)
        tip, ok = bank.point_behind(k, bank.left_edge, c, index, TIP_RATIO * np.maximum(r, 0))
    ok = ok & (inside > 0) & (r >= R_MIN)
    return r, tip, ok


def features(bank: ShapeBank, state: BrushState) -> np.ndarray:
    """The six state features ``(omega, phi, d, kappa1, kappa2, l)`` of the footprints."""
    k = state.shape
    omega = wrap_angle(state.velocity_angle - state.axis_angle)
    phi = wrap_angle(state.heading - state.axis_angle)
    d = relative_offset(state.delta, state.radius)
    kappa1 = bank.at_arc(k, bank.kappa, state.arc)
    kappa2 = bank.at_arc(k, bank.kappa, state.arc + state.radius / 3.0)
    return np.stack([omega, phi, d, kappa1, kappa2, state.label], 1)


def posture_change(x: np.ndarray, x_prev: np.ndarray) -> np.ndarray:
    """``Delta x``: 1 if ``x = x_prev = 0``, else ``(x - x_prev)^2 / (|x| + |x_prev|)^2``."""
    denom = (np.abs(x) + np.abs(x_prev)) ** 2
    both_zero = denom == 0
    return np.where(both_zero, 1.0, (x - x_prev) ** 2 / np.where(both_zero, 1.0, denom))


def location_energy(omega, d, style: str) -> np.ndarray:
    """``E_location``: ``tau1 |omega| + tau2 |d|``, plus ``5 tau2`` over the boundary."""
    tau1, tau2 = TAU[style]
    over = np.abs(d) > 1.0
    return tau1 * np.abs(omega) + tau2 * (np.abs(d) + 5.0 * over)


def check_reward(reward: str) -> None:
    """Raise ``ValueError`` unless ``reward`` is one of :data:`REWARDS`."""
    if reward not in REWARDS:
        raise ValueError(f"reward must be one of {REWARDS}, got {reward!r}")


def bounded(gain: np.ndarray, energy: np.ndarray, reward: str = DEFAULT_REWARD) -> np.ndarray:
    """The book's quotient ``gain / energy`` read as a reward in ``[0, 1]`` (module docstring):
    ``min(1, gain / energy)`` (``"capped"``) or ``gain / (gain + energy)``, i.e. ``q / (1 +
    q)`` of the quotient ``q`` (``"graded"``); both are 1 when ``energy = 0``."""
    check_reward(reward)
    if reward == "graded":
        total = gain + energy
        return np.where(total > 0, gain / np.where(total > 0, total, 1.0), 1.0)
    value = np.where(energy > 0, gain / np.where(energy > 0, energy, 1.0), 1.0)
    return np.minimum(value, 1.0)


def reward_of(
    new: np.ndarray,
    old: np.ndarray,
    blocked: np.ndarray,
    style: str,
    reward: str = DEFAULT_REWARD,
) -> np.ndarray:
    """The §7.4.2.3 reward of moves from footprints with features ``old`` to ``new``
    (rows of ``(omega, phi, d, kappa1, kappa2, l)``), bounded by 1 as ``reward`` says
    (:func:`bounded`, module docstring)."""
    e_loc = location_energy(new[:, 0], new[:, 2], style)
    e_post = (
        posture_change(new[:, 0], old[:, 0])
        + posture_change(new[:, 1], old[:, 1])
        + posture_change(new[:, 2], old[:, 2])
    ) / 3.0
    gain = 2.0 + np.abs(new[:, 3]) + np.abs(new[:, 4])
    value = bounded(gain, e_loc + e_post, reward)
    return np.where(blocked | (new[:, 5] == 0), 0.0, value)


def uncovered_fraction(
    state: BrushState, c: np.ndarray, r: np.ndarray, beta: np.ndarray
) -> np.ndarray:
    """Fraction of the leading rim of the circle ``(c, r)`` moving in direction ``beta``
    outside every remembered circle of each stroke."""
    ang = beta[:, None] + RIM[None, :]
    px = c[:, 0, None] + r[:, None] * np.cos(ang)  # (n, P)
    py = c[:, 1, None] + r[:, None] * np.sin(ang)
    cap = state.circles.shape[1]
    circ = state.circles
    used = np.arange(cap)[None, :] < np.minimum(state.n_circles, cap)[:, None]
    # Only circles that overlap the new one can hold a rim point: test those alone.
    gap = np.hypot(circ[:, :, 0] - c[:, 0, None], circ[:, :, 1] - c[:, 1, None])
    near = used & (gap < r[:, None] + circ[:, :, 2])
    k = int(near.sum(axis=1).max(initial=0))
    if k == 0:
        return np.ones(c.shape[0])
    pick = np.argsort(~near, axis=1, kind="stable")[:, :k]
    sub = np.take_along_axis(circ, pick[:, :, None], axis=1)  # (n, k, 3)
    valid = np.take_along_axis(near, pick, axis=1)
    dx = px[:, :, None] - sub[:, None, :, 0]
    dy = py[:, :, None] - sub[:, None, :, 1]
    # Strictly inside (with a 1e-6 px margin), so a rim point on an earlier rim is bare.
    inside = dx * dx + dy * dy < (sub[:, None, :, 2] - 1e-6) ** 2  # (n, P, k)
    inside &= valid[:, None, :]
    return 1.0 - inside.any(axis=2).mean(axis=1)


def step(
    bank: ShapeBank,
    state: BrushState,
    action: np.ndarray,
    style: str,
    reward: str = DEFAULT_REWARD,
) -> tuple[BrushState, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One move of every agent with turning angles ``action (n,)`` (Action 1).

    Returns ``(new_state, features (n, 6), reward (n,), blocked (n,), finished (n,))``;
    ``features`` are those of the new footprint with its coverage label. A blocked agent
    keeps its footprint and features. ``state`` is not modified. ``reward``: the reading of
    the reward (:data:`REWARDS`, module docstring).
    """
    check_style(style)
    check_reward(reward)
    a = np.asarray(action, dtype=float).reshape(-1)
    n = state.shape.shape[0]
    if a.shape[0] != n or not np.all(np.isfinite(a)):
        raise ValueError(f"action must be {n} finite turning angles, got {a}")
    k = state.shape
    old = features(bank, state)
    beta = state.axis_angle + a
    c = state.centre + (state.radius / 3.0)[:, None] * np.stack([np.cos(beta), np.sin(beta)], 1)
    idx, s1, th1, delta1 = bank.nearest(k, c, state.near)
    r, tip, ok = posture(bank, k, c, idx, delta1, style)
    label = (uncovered_fraction(state, c, np.maximum(r, 0), beta) >= NEW_AREA).astype(float)
    new = state.copy()
    go = np.flatnonzero(ok)
    new.centre[go] = c[go]
    new.radius[go] = r[go]
    new.tip[go] = tip[go]
    new.heading[go] = np.arctan2(c[go, 1] - tip[go, 1], c[go, 0] - tip[go, 0])
    new.velocity_angle[go] = beta[go]
    new.near[go], new.arc[go], new.axis_angle[go], new.delta[go] = (
        idx[go],
        s1[go],
        th1[go],
        delta1[go],
    )
    new.label[go] = label[go]
    feats = features(bank, new)
    blocked = ~ok
    r_move = reward_of(feats, old, blocked, style, reward)
    slot = new.n_circles[go] % new.circles.shape[1]  # a ring: the oldest circle is forgotten
    new.circles[go, slot, :2] = c[go]
    new.circles[go, slot, 2] = r[go]
    new.n_circles[go] += 1
    new.steps += 1
    finished = new.arc >= bank.length[k] - new.radius / 3.0
    return new, feats, r_move, blocked, finished
