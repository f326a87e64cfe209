"""Drawing LSCDE's mixture components in float32 (:meth:`LSCDE.sample_components`).

The log-weights of every active centre are one matrix product ``[x, ||x||^2, 1] @ C``
(``_sample_coef``); the exact draw inverts their cumulative sums in two levels (blocks of
``_BLOCK`` centres, then a centre), the truncated one searches only the centres whose weight
passes a cut relative to the row's largest.
"""

from __future__ import annotations

import numpy as np

_BLOCK = 64
"""Centres per block of the two-level categorical draw in :meth:`LSCDE.sample`."""
_CHUNK_ELEMENTS = 1 << 18
"""Float32 weights per row chunk of :meth:`LSCDE.sample` (1 MiB: stays in L2 cache)."""
_UNDERFLOW = 1e-20
"""Row weight sums below this (float32) are recomputed in float64 log space."""
_LOG_TINY32 = -87.0
"""``exp(-87)`` is the smallest normal float32 power of e (about 1.6e-38)."""


def _sample_coef(centers_x: np.ndarray, log_alpha: np.ndarray, sigma: float) -> np.ndarray:
    """``C`` with ``[x, ||x||^2, 1] @ C = log alpha - max log alpha - ||x - u||^2 / (2 s^2)``.

    Float32, columns padded to a multiple of ``_BLOCK`` with weight-0 (``-1e30``) centres.
    Every real column is ``<= 0`` up to rounding, so ``exp`` never overflows.
    """
    b, dx = centers_x.shape
    nb = -(-b // _BLOCK)
    coef = np.zeros((dx + 2, nb * _BLOCK), dtype=np.float32)
    coef[-1, b:] = -1e30
    s2 = sigma**2
    coef[:dx, :b] = (centers_x / s2).T
    coef[dx, :b] = -0.5 / s2
    coef[dx + 1, :b] = log_alpha - log_alpha.max() - (centers_x**2).sum(1) / (2.0 * s2)
    return coef


def _draw_centres(xs: np.ndarray, coef: np.ndarray, n_real: int, u: np.ndarray):
    """Inverse-CDF draw of one centre per row with float32 weights ``exp([x, |x|^2, 1] C)``.

    Columns from ``n_real`` on are padding and get weight 0. Returns the picks and the
    rows whose weights underflowed (to be redone in float64).
    """
    n = xs.shape[0]
    width = coef.shape[1]
    nb = width // _BLOCK
    xa = _augmented(xs)
    chunk = max(1, min(n, _CHUNK_ELEMENTS // width))
    buf = np.empty((chunk, width), dtype=np.float32)
    ones = np.ones(_BLOCK, dtype=np.float32)
    pick = np.empty(n, dtype=np.intp)
    lost = []
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        m = stop - start
        w = buf[:m]
        np.matmul(xa[start:stop], coef, out=w)
        # Clamp to the smallest normal float32 exponent: subnormal weights (x far from a
        # centre) make exp and the block sums ~10x slower, and weigh < 1e-14 of a kept row.
        np.maximum(w, _LOG_TINY32, out=w)
        np.exp(w, out=w)
        w[:, n_real:] = 0.0
        blocks = w.reshape(m, nb, _BLOCK)
        cdf = np.cumsum(blocks @ ones, axis=1, dtype=np.float64)
        total = cdf[:, -1]
        target = u[start:stop] * total
        # the first block whose cumulative weight reaches the target (it has weight > 0)
        blk = np.minimum((cdf < target[:, None]).sum(1), nb - 1)
        rows = np.arange(m)
        below = np.where(blk > 0, cdf[rows, blk - 1], 0.0)
        inner = blocks[rows, blk]
        k = _inverse_cdf(inner, target - below)
        pick[start:stop] = blk * _BLOCK + k
        bad = np.flatnonzero(~(total >= _UNDERFLOW))
        if bad.size:
            lost.append(start + bad)
    lost = np.concatenate(lost) if lost else np.empty(0, dtype=np.intp)
    return pick, lost


_SAMPLERS = ("exact", "truncated")
"""The values of ``LSCDE(sampler=...)``."""
_TRUNCATED_CHUNK_ELEMENTS = 1 << 20
"""Float32 log-weights per row chunk of the truncated draw (4 MiB): after the matrix
product each is read twice (maximum, comparison), so a chunk need not stay in L2 cache,
and the product is faster on more rows at once."""
_LOG_UNDERFLOW = float(np.log(_UNDERFLOW))


def _draw_truncated(xs, coef: np.ndarray, n_real: int, u: np.ndarray, tol: float):
    """Inverse-CDF draw of one centre per row from the centres whose float32 weight
    ``exp([x, |x|^2, 1] C)`` is at least ``tol / n_real`` times the row's largest.

    Returns the picks, the bound on each row's dropped mass (see
    :meth:`LSCDE.sample_components`) and the rows whose largest weight is under
    ``_UNDERFLOW`` (to be redone in float64; their picks and bounds are placeholders).
    Padding columns (``-1e30``) are never kept.
    """
    n = xs.shape[0]
    width = coef.shape[1]
    xa = _augmented(xs)
    log_cut = np.float32(np.log(tol / n_real))
    chunk = max(1, min(n, _TRUNCATED_CHUNK_ELEMENTS // width))
    buf = np.empty((chunk, width), dtype=np.float32)
    pick = np.zeros(n, dtype=np.intp)
    dropped = np.zeros(n)
    lost = []
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        m = stop - start
        z = buf[:m]
        np.matmul(xa[start:stop], coef, out=z)
        top = z.max(axis=1)
        keep = np.flatnonzero(z >= (top + log_cut)[:, None])  # row by row, ascending
        ends = np.searchsorted(keep, np.arange(1, m + 1) * width)
        counts = np.diff(ends, prepend=0)
        # each row's weights relative to its largest, so every row's sum is >= 1 and the
        # float64 cumulative sum over the chunk resolves the smallest kept weight
        w = z.ravel()[keep]
        w -= np.repeat(top, counts)
        np.exp(w, out=w)
        cdf = np.cumsum(w, dtype=np.float64)
        hi = cdf[ends - 1]
        lo = np.concatenate(([0.0], hi[:-1]))
        total = hi - lo
        # the first kept centre whose cumulative weight exceeds the target: never one
        # of the previous row, never a zero weight; rounding past the row's end falls
        # back to its last kept centre
        pos = np.minimum(np.searchsorted(cdf, lo + u[start:stop] * total, side="right"), ends - 1)
        pick[start:stop] = keep[pos] - np.arange(m) * width
        dropped[start:stop] = (n_real - counts) * (tol / n_real) / total
        bad = np.flatnonzero(~(top >= _LOG_UNDERFLOW))
        if bad.size:
            lost.append(start + bad)
    lost = np.concatenate(lost) if lost else np.empty(0, dtype=np.intp)
    return pick, dropped, lost


def _inverse_cdf(w: np.ndarray, target: np.ndarray) -> np.ndarray:
    """First index whose cumulative weight reaches ``target`` (``w >= 0``, rows).

    ``target`` is a uniform draw scaled to the row sum (:func:`_draw_centres`) or a
    fraction of it; rounding that puts it past the row's cumulative sum falls back to the
    row's last positive weight, so a zero-weight index is never returned.
    """
    cdf = np.cumsum(w, axis=1, dtype=np.float64)
    k = (cdf < target[:, None]).sum(1)
    last = w.shape[1] - 1 - np.argmax(w[:, ::-1] > 0, axis=1)
    return np.minimum(k, last)


def _augmented(xs: np.ndarray) -> np.ndarray:
    """``[x, ||x||^2, 1]`` per row in float32, the left factor of ``_sample_coef``'s
    log-weights."""
    xa = np.empty((xs.shape[0], xs.shape[1] + 2), dtype=np.float32)
    xa[:, :-2] = xs
    xa[:, -2] = (xs**2).sum(1)
    xa[:, -1] = 1.0
    return xa
