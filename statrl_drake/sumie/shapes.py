"""Stroke shapes for the brush agent (book §7.4.2.4, Figure 7.8).

A stroke shape is a closed contour without self-overlap with a start and an end point on its
medial axis. The book trains on 80 digitised real brush strokes; we have none, so strokes are
generated, and everything the agent sees is then measured back from the raster image, as it
would be from a scan:

1. **Generation** (:func:`ribbon`). A spine curve is integrated from a curvature profile
   ``kappa(s)`` (straight, curved, S-shaped, hooked) and given left/right half-width profiles
   (pressed start, tapering tail, bulging middle, asymmetric). The ribbon between the two
   offset curves is filled quad by quad with OpenCV (``cv2.fillConvexPoly``), so it has no
   self-overlap even where the spine bends tighter than the width, and the ends get round
   caps.
2. **Measurement** (:meth:`StrokeShape.from_mask`). The boundary is the outer contour of the
   mask (``cv2.findContours``). The medial axis is the ridge of the Euclidean distance
   transform (``cv2.distanceTransform``): along the normal of each guide-spine sample we take
   the maximum of the transform (sub-pixel, by a parabola through the three best samples),
   then smooth and resample the ridge at 1 px spacing. The half-width at an axis point is the
   transform's value there; the left and right widths are found by marching along the
   normal to the boundary. The ordered ridge is what the agent needs (a pixel skeleton
   would have to be ordered and pruned first, which is why scikit-image is not used). A
   guide spine is needed only to order the ridge: the generator's own spine, or for a photo
   region the principal-axis slicing of :mod:`statrl_drake.sumie.photo`.
3. **Curvature** of the axis: the derivative of the (Gaussian-smoothed) tangent angle with
   respect to arc length, and the book's feature ``kappa = (2/pi) arctan(0.05 / sqrt(r'))``
   (§7.4.2.1) with the curve radius ``r'`` measured in units of the canvas side (the book
   gives no unit; with pixels the feature would be ~0 for every stroke). The sign is the
   book's: negative for a left turn, positive for a right turn, with "left" as seen on the
   image when facing along the stroke.

Training library (Figure 7.8(a)): each shape is an upper part ``U_i``, a common part
``Omega`` and a lower part ``L_j``. :func:`training_library` combines 10 upper parts and 8
lower parts into the 80 training shapes, each tagged with one of the six basic ink styles of
Figure 7.5(c) (full ink, dry ink, first-half hollow, hollow, middle hollow, both-end hollow).
:func:`new_shapes` draws shapes from other families and parameter ranges (longer S curves,
hooks, asymmetric widths, tight bends), disjoint from the library by construction, for the
generalisation test of Figure 7.12.

Coordinates are pixels ``(x, y)`` with ``y`` pointing down (OpenCV's convention).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = [
    "INK_STYLES",
    "StrokeShape",
    "PartProfile",
    "ribbon",
    "compose",
    "training_library",
    "new_shapes",
    "straight_band",
    "sample_bilinear",
]

INK_STYLES = (
    "full_ink",
    "dry_ink",
    "first_half_hollow",
    "hollow",
    "middle_hollow",
    "both_end_hollow",
)
"""The six basic stroke styles of Figure 7.5(c): how the ink runs out along a stroke."""

CURVE_SCALE = 0.05
"""The constant of the book's curvature feature ``(2/pi) arctan(0.05 / sqrt(r'))``."""


def sample_bilinear(image: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Bilinear samples of a 2-D (or stacked 3-D ``(K, H, W)`` with ``xy[..., 2]`` the index)
    array at fractional pixel positions ``xy (..., 2)``; clamped at the border."""
    xy = np.asarray(xy, dtype=float)
    h, w = image.shape[-2:]
    x = np.clip(xy[..., 0], 0.0, w - 1.000001)
    y = np.clip(xy[..., 1], 0.0, h - 1.000001)
    x0 = np.floor(x).astype(np.intp)
    y0 = np.floor(y).astype(np.intp)
    fx, fy = x - x0, y - y0
    if image.ndim == 2:
        v00, v01 = image[y0, x0], image[y0, x0 + 1]
        v10, v11 = image[y0 + 1, x0], image[y0 + 1, x0 + 1]
    else:
        k = xy[..., 2].astype(np.intp)
        v00, v01 = image[k, y0, x0], image[k, y0, x0 + 1]
        v10, v11 = image[k, y0 + 1, x0], image[k, y0 + 1, x0 + 1]
    return (v00 * (1 - fx) + v01 * fx) * (1 - fy) + (v10 * (1 - fx) + v11 * fx) * fy


def _tangents(points: np.ndarray) -> np.ndarray:
    d = np.gradient(points, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    n[n == 0] = 1.0
    return d / n


def _left_normals(tangents: np.ndarray) -> np.ndarray:
    # With y down, the screen-left of a direction (tx, ty) is (ty, -tx).
    return np.stack([tangents[:, 1], -tangents[:, 0]], axis=1)


def _resample(points: np.ndarray, spacing: float = 1.0) -> np.ndarray:
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < spacing:
        raise ValueError(f"the curve is shorter ({s[-1]:.3g} px) than the spacing {spacing}")
    t = np.arange(0.0, s[-1] + 1e-9, spacing)
    return np.stack([np.interp(t, s, points[:, 0]), np.interp(t, s, points[:, 1])], axis=1)


def _smooth(values: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 with the ends padded by reflection-free edge values."""
    if sigma <= 0:
        return values
    half = int(math.ceil(3 * sigma))
    k = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    k /= k.sum()
    pad = [(half, half)] + [(0, 0)] * (values.ndim - 1)
    padded = np.pad(values, pad, mode="edge")
    if values.ndim == 1:
        return np.convolve(padded, k, mode="valid")
    return np.stack([np.convolve(padded[:, j], k, mode="valid") for j in range(values.shape[1])], 1)


@dataclass(frozen=True)
class StrokeShape:
    """One stroke shape, measured from its raster mask.

    Attributes
    ----------
    mask : numpy.ndarray of uint8, shape (H, W)
        255 inside the stroke, 0 outside.
    contour : numpy.ndarray, shape (n, 2)
        The outer boundary (``cv2.findContours``), pixel coordinates.
    axis : numpy.ndarray, shape (M, 2)
        The medial axis, ordered from the start point ``axis[0]`` to the end point
        ``axis[-1]``, 1 px apart.
    half_width, left_width, right_width : numpy.ndarray, shape (M,)
        Distance-transform value at each axis point; distance to the left/right boundary
        along the normal.
    curvature : numpy.ndarray, shape (M,)
        Signed geometric curvature ``1/px`` of the axis (positive: turning left on screen).
    kappa : numpy.ndarray, shape (M,)
        The book's feature ``(2/pi) arctan(0.05 / sqrt(r'))``, negative for left turns.
    signed_distance : numpy.ndarray of float32, shape (H, W)
        Distance to the boundary, positive inside, negative outside.
    ink_style : str
        One of :data:`INK_STYLES`, how a stroke drawn on it runs out of ink.
    name : str
    """

    mask: np.ndarray
    contour: np.ndarray
    axis: np.ndarray
    half_width: np.ndarray
    left_width: np.ndarray
    right_width: np.ndarray
    curvature: np.ndarray
    kappa: np.ndarray
    signed_distance: np.ndarray
    ink_style: str = "full_ink"
    name: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def length(self) -> float:
        """Arc length of the medial axis in pixels."""
        return float(self.axis.shape[0] - 1)

    @property
    def size(self) -> tuple[int, int]:
        """``(H, W)`` of the canvas."""
        return self.mask.shape

    @property
    def start(self) -> np.ndarray:
        return self.axis[0].copy()

    @property
    def end(self) -> np.ndarray:
        return self.axis[-1].copy()

    @classmethod
    def from_mask(
        cls,
        mask: np.ndarray,
        guide: np.ndarray,
        ink_style: str = "full_ink",
        name: str = "",
        smooth: float = 2.0,
        min_half_width: float = 1.5,
        meta: dict | None = None,
    ) -> StrokeShape:
        """Measure a stroke shape from a binary mask and a guide spine that orders its axis.

        Parameters
        ----------
        mask : array_like, shape (H, W)
            Nonzero inside the stroke; one connected region.
        guide : array_like, shape (n, 2)
            A rough spine from the start end to the end end (pixel coordinates); only the
            order and the normals are taken from it.
        smooth : float
            Gaussian sigma (in axis samples) of the ridge smoothing.
        min_half_width : float
            Axis points where the stroke is thinner than this are trimmed from both ends,
            so the start and end points are inside the stroke.
        """
        if ink_style not in INK_STYLES:
            raise ValueError(f"ink_style must be one of {INK_STYLES}, got {ink_style!r}")
        m = (np.asarray(mask) > 0).astype(np.uint8) * 255
        if m.ndim != 2 or not m.any():
            raise ValueError("mask must be a non-empty 2-D array")
        dist_in = cv2.distanceTransform(m, cv2.DIST_L2, 5)
        dist_out = cv2.distanceTransform(255 - m, cv2.DIST_L2, 5)
        # Half a pixel off each transform puts the zero level on the pixel edges.
        sdf = np.where(m > 0, dist_in - 0.5, 0.5 - dist_out).astype(np.float32)
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        contour = max(contours, key=cv2.contourArea).reshape(-1, 2).astype(float)

        g = _resample(np.asarray(guide, dtype=float), 1.0)
        gn = _left_normals(_tangents(_smooth(g, 3.0)))
        reach = float(dist_in.max()) + 2.0
        offsets = np.arange(-reach, reach + 1e-9, 0.25)
        probe = g[:, None, :] + offsets[None, :, None] * gn[:, None, :]
        values = sample_bilinear(dist_in, probe)
        best = np.argmax(values, axis=1)
        best = np.clip(best, 1, offsets.size - 2)
        rows = np.arange(g.shape[0])
        y0, y1, y2 = values[rows, best - 1], values[rows, best], values[rows, best + 1]
        denom = y0 - 2 * y1 + y2
        shift = np.where(np.abs(denom) > 1e-9, 0.5 * (y0 - y2) / np.where(denom == 0, 1, denom), 0)
        ridge = g + (offsets[best] + 0.25 * np.clip(shift, -1, 1))[:, None] * gn
        inside = values[rows, best] >= min_half_width
        if inside.sum() < 4:
            raise ValueError("the stroke is too thin or too short to have a medial axis")
        first, last = np.flatnonzero(inside)[[0, -1]]
        axis = _resample(_smooth(ridge[first : last + 1], smooth), 1.0)
        return cls._measured(m, contour, axis, sdf, dist_in, ink_style, name, meta or {})

    @classmethod
    def _measured(cls, m, contour, axis, sdf, dist_in, ink_style, name, meta) -> StrokeShape:
        tangent = _tangents(_smooth(axis, 2.0))
        normal = _left_normals(tangent)
        half = sample_bilinear(sdf, axis)
        steps = np.arange(0.0, float(dist_in.max()) * 3 + 4, 0.25)
        widths = []
        for sign in (1.0, -1.0):
            probe = axis[:, None, :] + sign * steps[None, :, None] * normal[:, None, :]
            outside = sample_bilinear(sdf, probe) <= 0
            first_out = np.where(outside.any(axis=1), np.argmax(outside, axis=1), steps.size - 1)
            widths.append(steps[first_out])
        theta = np.unwrap(np.arctan2(tangent[:, 1], tangent[:, 0]))
        # With y down, a left turn on screen decreases the image-frame angle.
        curvature = -_smooth(np.gradient(theta), 6.0)
        return cls(
            mask=m,
            contour=contour,
            axis=axis,
            half_width=half,
            left_width=widths[0],
            right_width=widths[1],
            curvature=curvature,
            kappa=kappa_feature(curvature, max(m.shape)),
            signed_distance=sdf,
            ink_style=ink_style,
            name=name,
            meta=dict(meta),
        )


def kappa_feature(curvature: np.ndarray, canvas_side: float) -> np.ndarray:
    """The book's ``(2/pi) arctan(0.05 / sqrt(r'))`` with ``r'`` in canvas-side units.

    ``curvature`` is the signed geometric curvature in 1/px (positive: left turn); the
    feature is negative for left turns (§7.4.2.1) and 0 on straight parts.
    """
    c = np.asarray(curvature, dtype=float)
    magnitude = (2.0 / math.pi) * np.arctan(CURVE_SCALE * np.sqrt(np.abs(c) * canvas_side))
    return -np.sign(c) * magnitude


# ----------------------------------------------------------------- generation
@dataclass(frozen=True)
class PartProfile:
    """One part of a stroke: length, curvature and width profiles over ``u in [0, 1]``.

    ``bend`` are knots of ``curvature * length`` (piecewise linear in ``u``), so a part turns
    by the mean of its interpolated bend, in radians; ``left``/``right`` are knots of the
    half-widths in px (``right`` defaults to ``left``).
    """

    length: float
    bend: tuple[float, ...]
    left: tuple[float, ...]
    right: tuple[float, ...] | None = None

    def sample(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u = np.linspace(0.0, 1.0, n)

        def interp(knots):
            return np.interp(u, np.linspace(0, 1, len(knots)), knots)

        left = interp(self.left)
        right = left if self.right is None else interp(self.right)
        kappa = interp(self.bend) / max(self.length, 1e-9)
        return kappa, left, right


def ribbon(
    parts: list[PartProfile],
    size: int = 160,
    heading: float = math.pi / 2,
    margin: float = 10.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Rasterise a ribbon stroke: ``(mask (size, size) uint8, spine (n, 2))``.

    The spine starts heading ``heading`` (image-frame radians; pi/2 is downwards), is
    integrated from the parts' curvature, and is then scaled and centred to fit the canvas
    with ``margin`` px to spare (widths scale with it).
    """
    kappa, left, right, ds = [], [], [], []
    for part in parts:
        n = max(int(round(part.length)), 2)
        k, wl, wr = part.sample(n)
        kappa.append(k)
        left.append(wl)
        right.append(wr)
        ds.append(np.full(n, part.length / n))
    kappa, left, right, ds = (np.concatenate(v) for v in (kappa, left, right, ds))
    # A left turn on screen (positive curvature) decreases the image-frame angle.
    theta = heading - np.cumsum(kappa * ds)
    pts = np.cumsum(np.stack([np.cos(theta), np.sin(theta)], 1) * ds[:, None], axis=0)
    normal = _left_normals(np.stack([np.cos(theta), np.sin(theta)], 1))
    lo = np.minimum((pts + left[:, None] * normal).min(0), (pts - right[:, None] * normal).min(0))
    hi = np.maximum((pts + left[:, None] * normal).max(0), (pts - right[:, None] * normal).max(0))
    scale = min(1.0, (size - 2 * margin) / float(np.max(hi - lo)))
    centre = 0.5 * (lo + hi)
    spine = (pts - centre) * scale + size / 2.0
    left_pts = spine + (left * scale)[:, None] * normal
    right_pts = spine - (right * scale)[:, None] * normal
    hi_res = 4  # sub-pixel accuracy: draw at 4x with cv2's fixed-point shift
    mask = np.zeros((size, size), np.uint8)
    poly = np.stack([left_pts[:-1], left_pts[1:], right_pts[1:], right_pts[:-1]], 1)
    for quad in np.round(poly * hi_res).astype(np.int32):
        cv2.fillConvexPoly(mask, quad, 255, cv2.LINE_8, shift=2)
    for i in (0, -1):
        radius = 0.5 * (left[i] + right[i]) * scale
        centre_i = spine[i] + 0.5 * (left[i] - right[i]) * scale * normal[i]
        c = tuple(int(v) for v in np.round(centre_i * hi_res))
        cv2.circle(mask, c, int(round(radius * hi_res)), 255, -1, cv2.LINE_8, shift=2)
    return mask, spine


def compose(
    parts: list[PartProfile],
    ink_style: str = "full_ink",
    name: str = "",
    size: int = 160,
    heading: float = math.pi / 2,
    meta: dict | None = None,
) -> StrokeShape:
    """Generate a ribbon from parts and measure it (see the module docstring)."""
    mask, spine = ribbon(parts, size=size, heading=heading)
    return StrokeShape.from_mask(mask, spine, ink_style=ink_style, name=name, meta=meta)


def straight_band(half_width: float = 10.0, length: float = 120.0, size: int = 160) -> StrokeShape:
    """A straight horizontal band of constant width with round caps (for tests)."""
    part = PartProfile(length, (0.0, 0.0), (half_width, half_width))
    return compose([part], name="band", size=size, heading=0.0)


# The parts of the training strokes (Figure 7.8(a)). Upper parts: how a stroke begins
# (pressed, pointed, hooked entry, slanted); lower parts: how it ends (tapering tail, blunt,
# flicked, curling). Bends are total turns in radians over the part; widths in px.
_UPPER = (
    PartProfile(30, (0.0, 0.0), (11, 12, 12)),  # blunt pressed start
    PartProfile(30, (0.0, 0.0), (4, 9, 12)),  # pointed entry
    PartProfile(35, (0.6, 0.3), (7, 11, 12)),  # entry curving right-to-left
    PartProfile(35, (-0.6, -0.3), (7, 11, 12)),  # entry curving the other way
    PartProfile(30, (0.0, 0.0), (14, 13, 12)),  # heavy blob start
    PartProfile(40, (0.9, 0.0), (6, 10, 12)),  # hooked entry
    PartProfile(40, (-0.9, 0.0), (6, 10, 12)),  # hooked entry, mirrored
    PartProfile(30, (0.2, 0.2), (10, 12, 12), (8, 10, 12)),  # asymmetric press
    PartProfile(30, (-0.2, -0.2), (8, 10, 12), (10, 12, 12)),  # asymmetric, mirrored
    PartProfile(35, (0.0, 0.0), (9, 10, 12)),  # plain start
)
_COMMON = PartProfile(50, (0.0, 0.0), (12, 12))
_LOWER = (
    PartProfile(45, (0.0, 0.0), (12, 7, 2)),  # tapering tail
    PartProfile(40, (0.0, 0.0), (12, 12, 11)),  # blunt end
    PartProfile(50, (0.0, 0.8), (12, 9, 3)),  # tail flicking left
    PartProfile(50, (0.0, -0.8), (12, 9, 3)),  # tail flicking right
    PartProfile(55, (0.5, 0.5), (12, 10, 6)),  # curved end
    PartProfile(55, (-0.5, -0.5), (12, 10, 6)),  # curved end, mirrored
    PartProfile(55, (0.6, -0.6), (12, 10, 4)),  # S-shaped tail
    PartProfile(45, (0.0, 0.0), (12, 14, 9)),  # swelling end
)


def training_library(size: int = 160, n: int = 80) -> list[StrokeShape]:
    """The 80 training shapes: every upper part ``U_i`` with the common part and every lower
    part ``L_j`` (10 x 8), the ink styles cycling through :data:`INK_STYLES`.

    Each shape is drawn on its own ``size x size`` canvas heading down (the stroke direction
    of Figure 7.8(b)). The list order is the training queue; ``n`` keeps its first ``n``
    shapes (built alone, for small runs). Built once per ``(size, n)`` and cached (the
    shapes are shared: do not modify their arrays).
    """
    if not 1 <= int(n) <= len(_UPPER) * len(_LOWER):
        raise ValueError(f"n must be in 1 ... {len(_UPPER) * len(_LOWER)}, got {n}")
    return list(_training_library(int(size), int(n)))


@functools.lru_cache(maxsize=8)
def _training_library(size: int, n: int) -> tuple[StrokeShape, ...]:
    shapes: list[StrokeShape] = []
    for i, upper in enumerate(_UPPER):
        for j, lower in enumerate(_LOWER):
            k = len(shapes)
            if k >= n:
                return tuple(shapes)
            shapes.append(
                compose(
                    [upper, _COMMON, lower],
                    ink_style=INK_STYLES[k % len(INK_STYLES)],
                    name=f"U{i}+Omega+L{j}",
                    size=size,
                    meta={"upper": i, "lower": j},
                )
            )
    return tuple(shapes)


def new_shapes(n: int = 8, seed: int = 12345, size: int = 200) -> list[StrokeShape]:
    """Shapes from families outside the training library (Figure 7.12).

    Long S curves, hooks bending more than the library's, strokes thickening and thinning
    twice, strongly asymmetric widths, and C-shaped arcs, with random parameters from
    ``seed``. None of them has the library's three-part structure.
    """
    rng = np.random.default_rng(seed)
    families = ("s_curve", "hook", "double_swell", "asymmetric", "arc")
    out = []
    for k in range(n):
        fam = families[k % len(families)]
        w = rng.uniform(8, 13)
        sign = rng.choice([-1.0, 1.0])
        if fam == "s_curve":
            b = sign * rng.uniform(1.2, 1.8)
            parts = [PartProfile(220, (b, b, -b, -b), (w * 0.6, w, w, w * 0.8, 2.5))]
        elif fam == "hook":
            parts = [
                PartProfile(130, (0.0, 0.0), (w * 0.8, w, w)),
                PartProfile(60, (sign * 2.2, sign * 2.2), (w, w * 0.7, 2.5)),
            ]
        elif fam == "double_swell":
            b = sign * rng.uniform(0.2, 0.6)
            parts = [PartProfile(200, (b, b), (w * 0.5, w * 1.2, w * 0.6, w * 1.2, 2.5))]
        elif fam == "asymmetric":
            b = sign * rng.uniform(0.4, 1.0)
            parts = [PartProfile(190, (b, b), (w * 1.3, w * 1.1, 3.0), (w * 0.6, w * 0.8, 3.0))]
        else:
            b = sign * rng.uniform(2.4, 3.2)
            parts = [PartProfile(210, (b, b), (w * 0.8, w, w, 2.5))]
        heading = rng.uniform(0.0, 2 * math.pi)
        out.append(
            compose(
                parts,
                ink_style=INK_STYLES[int(rng.integers(len(INK_STYLES)))],
                name=f"new_{fam}_{k}",
                size=size,
                heading=heading,
                meta={"family": fam},
            )
        )
    return out
