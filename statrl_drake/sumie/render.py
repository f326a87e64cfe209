"""Ink rendering of brush footprints on an OpenCV canvas (Figure 7.5(b), (c)).

A stroke is the sequence of footprints the brush left (each the drop-shaped hull of its
circle and tip). Rendering, at ``supersample`` times the canvas resolution:

1. Between consecutive footprints, ``interpolate - 1`` more are put by linear
   interpolation of centre, radius and tip, so the stroke's edge is smooth. Over the
   first three footprints the tip grows from the centre to its place (a pressed brush
   starts blunt).
2. Each footprint is filled anti-aliased (``cv2.fillPoly`` with ``LINE_AA`` and sub-pixel
   ``shift``) into its own patch, and multiplied by the brush's ink: a tuft of
   :data:`N_BRISTLES` bristles side by side across the footprint (across the direction of
   motion), each with its own ink load. Along the stroke the ink runs out (the quantity
   fades) and, by the stroke's ink style, bristles run dry: the six styles of Figure 7.5(c)
   are profiles of the dry fraction along the stroke (none for full ink, towards the end
   for dry ink, the first half, throughout, the middle, both ends). Dry bristles leave the
   white streaks of "flying white".
3. A stroke's darkness is the maximum over its footprints (a wet brush does not darken by
   passing twice); strokes combine like layered washes, ``1 - (1 - a)(1 - b)``.
4. A slight blur (ink bleeding into the paper), a paper grain, and an area-averaging
   downsample give the final RGB image.

Everything is deterministic for a given ``seed``.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from statrl_drake.sumie.shapes import INK_STYLES

__all__ = ["N_BRISTLES", "ink_profile", "drop_polygon", "StrokeInk", "Canvas", "stroke_picture"]

N_BRISTLES = 40
PAPER_RGB = np.array([244, 239, 226], dtype=float) / 255.0
INK_RGB = np.array([18, 18, 24], dtype=float) / 255.0
OBLIQUE_SHADE = 0.6
"""How much thinner the ink is on the tip side of an oblique stroke."""


def ink_profile(style: str, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(ink quantity, dry fraction)`` along a stroke, ``u in [0, 1]`` from start to end."""
    if style not in INK_STYLES:
        raise ValueError(f"style must be one of {INK_STYLES}, got {style!r}")
    u = np.asarray(u, dtype=float)
    bump = np.exp(-0.5 * ((u - 0.5) / 0.16) ** 2)
    ends = np.exp(-0.5 * (u / 0.14) ** 2) + np.exp(-0.5 * ((1 - u) / 0.14) ** 2)
    quantity, dry = {
        "full_ink": (1.0 - 0.12 * u, 0.02 + 0.0 * u),
        "dry_ink": (1.0 - 0.45 * u, 0.05 + 0.6 * u**1.5),
        "first_half_hollow": (0.95 - 0.15 * u, 0.55 / (1 + np.exp((u - 0.45) / 0.06))),
        "hollow": (0.9 - 0.2 * u, 0.32 + 0.12 * u),
        "middle_hollow": (0.97 - 0.15 * u, 0.02 + 0.55 * bump),
        "both_end_hollow": (0.95 - 0.15 * u, 0.02 + 0.5 * ends),
    }[style]
    return np.clip(quantity, 0, 1), np.clip(dry, 0, 1)


def drop_polygon(centre, radius: float, tip, n: int = 40) -> np.ndarray:
    """The drop-shaped hull of a circle and its tip, as an ``(m, 2)`` polygon."""
    c = np.asarray(centre, dtype=float)
    q = np.asarray(tip, dtype=float)
    v = q - c
    dist = float(np.hypot(*v))
    if dist <= radius * 1.0001:
        ang = np.linspace(0, 2 * math.pi, n, endpoint=False)
        return c + radius * np.stack([np.cos(ang), np.sin(ang)], 1)
    base = math.atan2(v[1], v[0])
    half = math.acos(radius / dist)  # angle from CQ to the tangent points
    # The arc away from the tip, between the two tangent points.
    ang = base + np.linspace(half, 2 * math.pi - half, n)
    arc = c + radius * np.stack([np.cos(ang), np.sin(ang)], 1)
    return np.concatenate([arc, q[None]], 0)


class StrokeInk:
    """The bristles of one stroke: their ink loads and when each runs dry.

    ``seed`` fixes the bristles; the dryness thresholds drift slowly along the stroke so
    streaks start and stop rather than switching at random per footprint.
    """

    def __init__(self, style: str, seed: int, intensity: float = 1.0) -> None:
        ink_profile(style, np.zeros(1))  # validates the style
        rng = np.random.default_rng(seed)
        self.style = style
        self.intensity = float(intensity)
        across = np.linspace(-1.0, 1.0, N_BRISTLES)
        # Outer bristles hold less ink and run dry first: the edge of a stroke is broken.
        self.load = (0.82 + 0.18 * rng.random(N_BRISTLES)) * (1.0 - 0.22 * np.abs(across) ** 4)
        self.threshold = rng.random(N_BRISTLES) * (1.0 - 0.35 * np.abs(across) ** 3)
        self.drift = rng.standard_normal((N_BRISTLES, 4)) * 0.12
        self.spread = 0.05 + 0.05 * rng.random(N_BRISTLES)

    def bristles(self, u) -> np.ndarray:
        """Ink of each bristle at positions ``u`` along the stroke: ``(len(u), N_BRISTLES)``
        in ``[0, 1]`` (one row for a scalar ``u``)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        quantity, dry = ink_profile(self.style, u)
        basis = np.stack([np.ones_like(u), np.sin(np.pi * u), np.sin(2 * np.pi * u), u], 1)
        z = self.threshold[None, :] + basis @ self.drift.T
        # A soft threshold: bristles near it are half dry (a grey, broken trace).
        wet = 1.0 / (1.0 + np.exp((dry[:, None] - z) / self.spread[None, :]))
        load = self.intensity * quantity[:, None] * self.load[None, :]
        return load * (0.06 + 0.94 * wet)


class Canvas:
    """A sumi-e canvas of ``(height, width)`` px painted at ``supersample`` x resolution.

    :meth:`paint` adds a stroke; :meth:`image` returns the RGB picture (uint8).
    """

    def __init__(self, height: int, width: int, supersample: int = 3, seed: int = 0) -> None:
        if height < 1 or width < 1 or supersample < 1:
            raise ValueError(f"bad canvas size {height} x {width} x {supersample}")
        self.height, self.width, self.ss = int(height), int(width), int(supersample)
        self.seed = int(seed)
        self.dark = np.zeros((self.height * self.ss, self.width * self.ss), np.float32)

    def paint(
        self,
        centres: np.ndarray,
        radii: np.ndarray,
        tips: np.ndarray,
        style: str = "full_ink",
        seed: int = 0,
        intensity: float = 1.0,
        interpolate: int = 3,
        tip_side_shade: float = 0.0,
    ) -> None:
        """Add one stroke given its footprints (centres ``(F, 2)``, radii ``(F,)``, tips).

        ``tip_side_shade`` in ``[0, 1)`` thins the ink towards the stroke's left edge (the
        side of the tip in the oblique style, where the tuft lies on its side and the tip
        carries less ink than the belly); 0 for the upright style.
        """
        if not 0.0 <= tip_side_shade < 1.0:
            raise ValueError(f"tip_side_shade must be in [0, 1), got {tip_side_shade}")
        c = np.asarray(centres, dtype=float).reshape(-1, 2)
        r = np.asarray(radii, dtype=float).reshape(-1)
        q = np.asarray(tips, dtype=float).reshape(-1, 2)
        if not (c.shape[0] == r.shape[0] == q.shape[0]) or c.shape[0] == 0:
            raise ValueError("centres, radii and tips must have the same number of footprints")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(r)) and np.all(np.isfinite(q))):
            raise ValueError("footprints must be finite")
        c, r, q = _interpolated(c, r, q, max(int(interpolate), 1))
        # The tip trails in as the pressed brush starts to move: a blunt start, not a spike.
        grow = np.minimum(1.0, np.arange(c.shape[0]) / (3.0 * max(int(interpolate), 1)))
        q = c + (q - c) * grow[:, None]
        ink = StrokeInk(style, seed, intensity)
        motion = np.gradient(c, axis=0) if c.shape[0] > 1 else np.array([[1.0, 0.0]])
        norm = np.linalg.norm(motion, axis=1, keepdims=True)
        motion = np.where(norm > 1e-9, motion / np.maximum(norm, 1e-9), [1.0, 0.0])
        stroke = np.zeros_like(self.dark)
        ss = self.ss
        n = c.shape[0]
        loads = ink.bristles(np.arange(n) / max(n - 1, 1))
        # Bristle 0 is on the stroke's left (screen-left of the motion).
        loads *= 1.0 - tip_side_shade * (1.0 - np.linspace(0.0, 1.0, N_BRISTLES)) ** 1.5
        bristle_index = np.arange(N_BRISTLES)
        for f in range(n):
            poly = drop_polygon(c[f] * ss, r[f] * ss, q[f] * ss)
            lo = np.floor(poly.min(0)).astype(int) - 2
            hi = np.ceil(poly.max(0)).astype(int) + 3
            lo = np.maximum(lo, 0)
            hi = np.minimum(hi, [stroke.shape[1], stroke.shape[0]])
            if np.any(hi <= lo):
                continue
            patch = np.zeros((hi[1] - lo[1], hi[0] - lo[0]), np.uint8)
            pts = np.round((poly - lo) * 16).astype(np.int32)
            cv2.fillPoly(patch, [pts], 255, cv2.LINE_AA, shift=4)
            alpha = patch.astype(np.float32) / 255.0
            # Lateral position of each pixel across the footprint, mapped onto the bristles.
            normal = np.array([-motion[f, 1], motion[f, 0]])
            lateral = (poly - c[f] * ss) @ normal
            lmin, lmax = float(lateral.min()), float(lateral.max())
            xs = np.arange(lo[0], hi[0]) + 0.5 - c[f, 0] * ss
            ys = np.arange(lo[1], hi[1]) + 0.5 - c[f, 1] * ss
            v = xs[None, :] * normal[0] + ys[:, None] * normal[1]
            pos = np.clip((v - lmin) / max(lmax - lmin, 1e-6), 0, 1) * (N_BRISTLES - 1)
            texture = np.interp(pos.ravel(), bristle_index, loads[f]).reshape(pos.shape)
            region = stroke[lo[1] : hi[1], lo[0] : hi[0]]
            np.maximum(region, alpha * texture.astype(np.float32), out=region)
        # Wet ink spreads a little into the paper.
        stroke = cv2.GaussianBlur(stroke, (0, 0), 0.45 * ss)
        self.dark = 1.0 - (1.0 - self.dark) * (1.0 - np.clip(stroke, 0, 1))

    def image(self) -> np.ndarray:
        """The painting as an ``(H, W, 3)`` RGB uint8 image."""
        rng = np.random.default_rng(self.seed)
        grain = cv2.GaussianBlur(
            rng.standard_normal(self.dark.shape).astype(np.float32), (0, 0), 1.2 * self.ss
        )
        grain *= 0.35 / max(float(grain.std()), 1e-9)
        dark = np.clip(self.dark * (1.0 + 0.08 * grain), 0, 1)
        small = cv2.resize(dark, (self.width, self.height), interpolation=cv2.INTER_AREA)
        paper_grain = cv2.resize(grain, (self.width, self.height), interpolation=cv2.INTER_AREA)
        paper = PAPER_RGB[None, None, :] * (1.0 + 0.012 * paper_grain[..., None])
        rgb = paper * (1.0 - small[..., None]) + INK_RGB[None, None, :] * small[..., None]
        return np.clip(np.round(rgb * 255.0), 0, 255).astype(np.uint8)


def _interpolated(c, r, q, k):
    if k == 1 or c.shape[0] < 2:
        return c, r, q
    t = np.arange((c.shape[0] - 1) * k + 1) / k
    i = np.minimum(np.floor(t).astype(int), c.shape[0] - 2)
    f = (t - i)[:, None]
    return (
        c[i] * (1 - f) + c[i + 1] * f,
        r[i] * (1 - f[:, 0]) + r[i + 1] * f[:, 0],
        q[i] * (1 - f) + q[i + 1] * f,
    )


def stroke_picture(
    shape,
    centres: np.ndarray,
    radii: np.ndarray,
    tips: np.ndarray,
    seed: int = 0,
    outline: bool = True,
    supersample: int = 3,
    brush_style: str = "upright",
) -> np.ndarray:
    """One stroke painted on its shape's canvas, with the shape's contour as a faint line.

    ``brush_style="oblique"`` paints with :data:`OBLIQUE_SHADE` (see :meth:`Canvas.paint`).
    """
    h, w = shape.size
    canvas = Canvas(h, w, supersample, seed)
    shade = OBLIQUE_SHADE if brush_style == "oblique" else 0.0
    if len(radii):
        canvas.paint(centres, radii, tips, style=shape.ink_style, seed=seed, tip_side_shade=shade)
    img = canvas.image()
    if outline:
        contour = np.round(shape.contour * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [contour], True, (150, 150, 160), 1, cv2.LINE_AA, shift=4)
    return img
