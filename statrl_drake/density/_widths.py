"""The per-input width search of ``LSCDE(widths="per_input")`` (book §10.1.3 allows a width
per coordinate of ``s``, ``a`` and ``s'``): coordinate-wise descent on the cross-validated
loss, started from the shared width."""

from __future__ import annotations

import numpy as np

_IGNORE = 1e3
"""Widest width the per-input search tries, times the shared width: an input at it is
ignored (its kernel factor is above 0.9999 across ten standard deviations)."""
_NARROWEST = 1e-3
"""Narrowest width the per-input search tries, times the shared width."""
_SEARCH_TOL = 1e-3
"""A move of the per-input search is taken when it lowers the cross-validated criterion
by more than this (nats per held-out sample with ``cv_loss="kl"``)..."""
_SEARCH_SE = 1.0
"""... and, with the log loss, by more than this many standard errors of the per-sample
loss differences (a move the folds cannot tell from noise is not taken)."""


def search_widths(est, Xs, Ys, sigma0: float, lams: np.ndarray, folds):
    """Per-coordinate widths by coordinate-wise search on the cross-validated loss.

    Starts from the shared width ``sigma0`` (every input and output), works on
    ``log`` widths: for each coordinate in turn, first the input dropped (width
    ``_IGNORE * sigma0``), then steps up (or, failing that, down) by ``step`` while the
    held-out criterion falls by more than ``_SEARCH_TOL``; sweeps use steps
    ``log 2, log 2, log sqrt 2, ...`` (``width_sweeps`` of them; a sweep that moves
    nothing shortens the step, the last one ends the search). Each trial is scored over
    the three grid ``lam`` nearest the current best (after each sweep the whole grid
    is scored again), with the criterion in standardised output units (the Jacobian
    of a rescaled output is added), so every move lowers the same cross-validated
    loss the shared grid minimised.

    Returns ``(input_widths, output_widths, lam, record)``.
    """
    dx, dy = Xs.shape[1], Ys.shape[1]
    kl = est.cv_loss == "kl"
    lo, hi = np.log(sigma0 * _NARROWEST), np.log(sigma0 * _IGNORE)
    cx0, cy0 = est.centers_x_, est.centers_y_
    evaluations = 0

    def score(lw: np.ndarray, cols: np.ndarray):
        """(mean criterion, its lam's index, per-sample losses or None)."""
        nonlocal evaluations
        evaluations += 1
        w = np.exp(lw)
        wx, wy = w[:dx], w[dx:]
        out = est._cv_path(
            Xs / wx, Ys / wy, 1.0, [1.0], lams[cols] / np.prod(wy), folds,
            cx=cx0 / wx, cy=cy0 / wy, batched=True, centre_rows=est._centre_rows,
            per_point=kl,
        )[0]
        if kl:
            pts = out + np.sum(np.log(wy))
            crit = pts.mean(axis=0)
        else:
            pts, crit = None, out / np.prod(wy)
        crit = np.where(np.isfinite(crit), crit, np.inf)
        j = int(np.argmin(crit))
        return float(crit[j]), int(cols[j]), None if pts is None else pts[:, j]

    def better(sc, pts, best, best_pts) -> bool:
        """Lower by more than ``_SEARCH_TOL`` and (log loss) by more than
        ``_SEARCH_SE`` standard errors of the per-sample differences."""
        if not sc < best - _SEARCH_TOL:
            return False
        if pts is None or best_pts is None:
            return True
        d = best_pts - pts
        if not np.all(np.isfinite(d)):
            return True
        return bool(d.mean() > _SEARCH_SE * d.std(ddof=1) / np.sqrt(d.size))

    def window(j: int) -> np.ndarray:
        return np.arange(max(0, j - 1), min(len(lams), j + 2))

    all_cols = np.arange(len(lams))
    lw = np.full(dx + dy, np.log(sigma0))
    best, j, best_pts = score(lw, all_cols)
    if not np.isfinite(best):
        raise RuntimeError("LSCDE width search: the shared width gave no density")
    record = {"initial": best, "sweeps": []}
    sweeps = int(est.width_sweeps)
    if sweeps < 0:
        raise ValueError(f"width_sweeps must be >= 0, got {est.width_sweeps}")
    steps = [np.log(2.0)] * 2 + [np.log(2.0) / 2.0**k for k in range(1, max(1, sweeps))]
    level = 0
    for _sweep in range(sweeps):
        step = steps[min(level, len(steps) - 1)]
        moved = 0
        for c in range(dx + dy):
            if c < dx and lw[c] < hi:  # drop the input
                trial = lw.copy()
                trial[c] = hi
                sc, jj, pts = score(trial, window(j))
                if better(sc, pts, best, best_pts):
                    lw, best, j, best_pts, moved = trial, sc, jj, pts, moved + 1
                    continue
            for direction in (1.0, -1.0):
                went = False
                while True:
                    trial = lw.copy()
                    trial[c] = np.clip(lw[c] + direction * step, lo, hi)
                    if trial[c] == lw[c]:
                        break
                    sc, jj, pts = score(trial, window(j))
                    if not better(sc, pts, best, best_pts):
                        break
                    lw, best, j, best_pts, went = trial, sc, jj, pts, True
                    moved += 1
                if went:
                    break
        best, j, best_pts = score(lw, all_cols)
        record["sweeps"].append({"step": float(step), "moves": moved, "score": best})
        if moved == 0:
            if level >= 2:
                break
            level = max(level + 1, 2)
        else:
            level += 1
    record["evaluations"] = evaluations
    record["final"] = best
    w = np.exp(lw)
    return w[:dx], w[dx:], float(lams[j]), record
