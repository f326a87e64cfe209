"""Photo conversion into sumi-e strokes (book §7.4.3, Figure 7.13).

The book shows photographs turned into ink paintings with the learned brush but does not
describe the pipeline; ours:

1. **Segment** (OpenCV). The photo is converted to grey, smoothed with a bilateral filter
   (edges kept) and clustered by ``cv2.kmeans`` into ``n_levels`` tones. Each tone darker
   than the lightest gives one layer: the pixels of that tone or darker, cleaned by a
   morphological opening and closing, split into connected components; small ones are
   dropped.
2. **Strokes from regions.** A region is cut into parallel strips along its principal axis
   (``cv2.PCACompute2`` of its pixel coordinates), each at most ``2 * max_half_width`` wide,
   so every piece is long and narrow like a brush stroke (neighbouring strips overlap by a
   fifth; lighter tones use broader strips and paler ink). Each connected piece of a strip
   long enough becomes a :class:`~statrl_drake.sumie.shapes.StrokeShape`, its medial axis
   measured as for any shape, with a guide spine running along the strip (the mean
   cross-position of the piece at each position along it).
3. **Paint.** The learned policy draws every stroke (:func:`statrl_drake.sumie.env.draw`),
   and :class:`~statrl_drake.sumie.render.Canvas` renders them, light tones first with thin
   ink, the darkest last with full ink, as washes are laid in ink painting.

The photograph is one that ships with matplotlib (``grace_hopper.jpg`` in its sample
data), so nothing is downloaded.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from statrl_drake.sumie import env as E
from statrl_drake.sumie.brush import ShapeBank, start_valid
from statrl_drake.sumie.render import Canvas
from statrl_drake.sumie.shapes import INK_STYLES, StrokeShape

__all__ = ["sample_photo", "segment", "region_strokes", "PhotoStrokes", "convert", "paint"]


def sample_photo(width: int = 240) -> np.ndarray:
    """matplotlib's ``grace_hopper.jpg`` as RGB uint8, resized to ``width`` px wide."""
    import matplotlib.cbook

    with matplotlib.cbook.get_sample_data("grace_hopper.jpg") as f:
        data = np.frombuffer(f.read(), np.uint8)
    bgr = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if bgr is None:
        raise OSError("could not decode matplotlib's grace_hopper.jpg")
    h = int(round(bgr.shape[0] * width / bgr.shape[1]))
    bgr = cv2.resize(bgr, (int(width), h), interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def segment(rgb: np.ndarray, n_levels: int = 4, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(labels (H, W), tones (n_levels,))``: k-means tones of the smoothed grey image,
    relabelled so 0 is the darkest."""
    if n_levels < 2:
        raise ValueError(f"n_levels must be >= 2, got {n_levels}")
    grey = cv2.cvtColor(np.asarray(rgb, np.uint8), cv2.COLOR_RGB2GRAY)
    smooth = cv2.bilateralFilter(grey, 9, 40, 7)
    cv2.setRNGSeed(int(seed) % 2**31)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 0.5)
    data = smooth.reshape(-1, 1).astype(np.float32)
    _, labels, centres = cv2.kmeans(data, n_levels, None, criteria, 3, cv2.KMEANS_PP_CENTERS)
    order = np.argsort(centres[:, 0])
    rank = np.empty_like(order)
    rank[order] = np.arange(n_levels)
    return rank[labels[:, 0]].reshape(grey.shape), centres[order, 0]


def region_strokes(
    region: np.ndarray,
    max_half_width: float = 7.0,
    min_length: float = 14.0,
    ink_style: str = "full_ink",
    name: str = "",
) -> list[StrokeShape]:
    """Cut one region mask into strips along its principal axis and measure each piece."""
    ys, xs = np.nonzero(region)
    if xs.size < 10:
        return []
    pts = np.stack([xs, ys], 1).astype(np.float64)
    mean, vectors, _ = cv2.PCACompute2(pts, mean=None)
    along, across = vectors[0], vectors[1]
    v = (pts - mean[0]) @ across
    band = 2.0 * max_half_width
    # Strips overlap by a fifth of their width, so neighbouring strokes leave no paper gaps.
    edges = np.arange(v.min(), v.max() + band, 0.8 * band)
    out = []
    h, w = region.shape
    for lo in edges[:-1]:
        sel = (v >= lo) & (v < lo + band)
        if sel.sum() < min_length * 2:
            continue
        strip = np.zeros((h, w), np.uint8)
        strip[ys[sel], xs[sel]] = 255
        n_comp, comp = cv2.connectedComponents(strip, connectivity=8)
        for c in range(1, n_comp):
            piece = comp == c
            py, px = np.nonzero(piece)
            pu = (np.stack([px, py], 1) - mean[0]) @ along
            pv = (np.stack([px, py], 1) - mean[0]) @ across
            if pu.max() - pu.min() < min_length:
                continue
            bins = np.arange(pu.min(), pu.max() + 1.0, 2.0)
            idx = np.digitize(pu, bins)
            centre_v = np.array([pv[idx == i].mean() for i in np.unique(idx)])
            centre_u = np.array([pu[idx == i].mean() for i in np.unique(idx)])
            guide = mean[0] + centre_u[:, None] * along + centre_v[:, None] * across
            try:
                shape = StrokeShape.from_mask(
                    piece.astype(np.uint8) * 255, guide, ink_style=ink_style, name=name
                )
            except ValueError:
                continue  # too thin for a medial axis
            if shape.length >= min_length:
                out.append(shape)
    return out


@dataclass(frozen=True)
class PhotoStrokes:
    """Stroke shapes of a photo, each with its layer (0 darkest) and ink intensity."""

    shapes: list
    layers: np.ndarray
    intensity: np.ndarray
    size: tuple[int, int]


def convert(
    rgb: np.ndarray,
    n_levels: int = 4,
    max_half_width: float = 7.0,
    min_area: int = 60,
    seed: int = 0,
) -> PhotoStrokes:
    """Segment the photo and turn every region into stroke shapes (module docstring)."""
    labels, _ = segment(rgb, n_levels, seed)
    rng = np.random.default_rng(seed)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    shapes, layers, intensity = [], [], []
    for level in range(n_levels - 1):
        layer = ((labels <= level) * 255).astype(np.uint8)
        layer = cv2.morphologyEx(layer, cv2.MORPH_OPEN, kernel)
        layer = cv2.morphologyEx(layer, cv2.MORPH_CLOSE, kernel)
        n_comp, comp, stats, _ = cv2.connectedComponentsWithStats(layer, connectivity=8)
        for c in range(1, n_comp):
            if stats[c, cv2.CC_STAT_AREA] < min_area:
                continue
            style = INK_STYLES[int(rng.integers(len(INK_STYLES)))] if level > 0 else "full_ink"
            # Lighter tones are laid with broader, paler strokes.
            width = max_half_width * (1.0 + 0.5 * level)
            for s in region_strokes(comp == c, width, ink_style=style):
                shapes.append(s)
                layers.append(level)
                intensity.append(1.0 / (1.0 + 0.9 * level))
    return PhotoStrokes(shapes, np.array(layers), np.array(intensity), labels.shape)


def paint(
    strokes: PhotoStrokes, policy, style: str = "upright", seed: int = 0, max_steps: int = 200
) -> np.ndarray:
    """Draw every stroke with the policy and render them, light layers first (RGB)."""
    h, w = strokes.size
    canvas = Canvas(h, w, supersample=2, seed=seed)
    if not strokes.shapes:
        return canvas.image()
    bank = ShapeBank.of(strokes.shapes)
    usable = np.flatnonzero(start_valid(bank, style))  # a few tiny pieces have no footprint
    drawn = dict(
        zip(
            usable,
            E.draw([strokes.shapes[i] for i in usable], policy, style, max_steps=max_steps),
            strict=True,
        )
    )
    order = [i for i in np.argsort(-strokes.layers, kind="stable") if i in drawn]
    for i in order:
        s = drawn[i]
        canvas.paint(
            s.centres,
            s.radii,
            s.tips,
            style=strokes.shapes[i].ink_style,
            seed=seed * 7919 + int(i),
            intensity=float(strokes.intensity[i]),
        )
    return canvas.image()
