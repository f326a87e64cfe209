"""The statistics and figure saving every experiment shares.

Runs of an experiment are independent repetitions of its protocol; the methods of one run
share its seed (and, where there is one, its initial prior and data), so per-run numbers
of two methods are *paired* by run.

- :func:`mean_se`: mean and standard error over runs.
- :func:`paired`, :func:`best`, :func:`unpaired`: a claim of the book ("A beats B", "A is
  the best of these", "A is larger than B" for runs that share nothing) tested on the runs
  with a one-sided t-test of the claimed direction.
- :func:`mark_best`: the book's marks in tables and curves, the best mean and the methods
  a two-sided paired t-test cannot tell from it.
- :func:`pyplot`, :func:`errorbar` and :func:`save_figure`: figures drawn off-screen in one
  style and written to a file.

Verdicts of a claim: ``"supported"`` (the claimed direction is significant at ``alpha``),
``"contradicted"`` (the opposite direction is), ``"not significant"`` (neither), or
``"too few runs"`` (fewer than 2). A verdict is about these runs at this level only.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = [
    "ALPHA",
    "best",
    "errorbar",
    "mark_best",
    "mean_se",
    "paired",
    "pyplot",
    "save_figure",
    "unpaired",
]

ALPHA = 0.05
"""Level of every test."""


# --------------------------------------------------------------------- mean and error
def mean_se(values) -> tuple:
    """Mean and standard error over runs (axis 0).

    The standard error is the sample standard deviation (``ddof = 1``) over ``sqrt(n)``,
    0 for a single run.

    Parameters
    ----------
    values : array_like, shape (n_runs,) or (n_runs, ...)
        One number (or one curve, one array) per run.

    Returns
    -------
    mean, se : float or numpy.ndarray
        Floats for one number per run, arrays of the shape of one run's values otherwise.

    Raises
    ------
    ValueError
        For no runs at all.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim == 0 or v.shape[0] == 0:
        raise ValueError(f"values must hold at least one run, got shape {v.shape}")
    n = v.shape[0]
    mean = v.mean(axis=0)
    se = v.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.zeros_like(mean)
    if v.ndim == 1:
        return float(mean), float(se)
    return mean, se


# ------------------------------------------------------------------------ claims
def paired(a: Sequence[float], b: Sequence[float], claim: str, a_name: str, b_name: str,
           alpha: float = ALPHA) -> dict:  # fmt: skip
    """The claim "``a`` is larger than ``b``", tested on runs paired by index.

    ``d_i = a_i - b_i``, ``t = mean(d) / se(d)`` with ``n - 1`` degrees of freedom,
    ``p = P(T >= t)``.

    Returns ``claim``, the names, ``n_runs``, ``mean_difference`` (``a - b``) and its
    standard error, ``t``, the one-sided ``p_value`` of the claimed direction, ``alpha``
    and ``verdict``. ``t`` and ``p_value`` are ``None`` for fewer than 2 runs; for a
    constant non-zero difference ``t`` is ``None`` and ``p_value`` is 0 or 1.

    Raises
    ------
    ValueError
        If ``a`` and ``b`` are not 1-D of one length, or hold NaN or inf.
    """

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"a and b must be equal-length 1-D sequences, got {a.shape}, {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"{claim!r}: the per-run values contain NaN or inf")
    d = a - b
    n = d.size
    out = {"claim": claim, "a": a_name, "b": b_name, "n_runs": int(n),
           "mean_difference": float(d.mean()) if n else None, "se_difference": None,
           "t": None, "p_value": None, "alpha": alpha}  # fmt: skip
    if n < 2:
        out["verdict"] = "too few runs"
        return out
    return _t_test(out, float(d.mean()), float(d.std(ddof=1) / math.sqrt(n)), n - 1, alpha)


def _t_test(out: dict, difference: float, se: float, df: float, alpha: float) -> dict:
    """Fill ``se_difference``, ``t``, the one-sided ``p_value`` of ``difference > 0`` under a
    t distribution with ``df`` degrees of freedom, and the ``verdict``, into ``out``."""
    from scipy import stats

    out["se_difference"] = se
    if se == 0.0:
        p = 0.0 if difference > 0 else 1.0
        p_opposite = 0.0 if difference < 0 else 1.0
    else:
        t = difference / se
        out["t"] = float(t)
        p, p_opposite = float(stats.t.sf(t, df)), float(stats.t.cdf(t, df))
    out["p_value"] = p
    if p < alpha:
        out["verdict"] = "supported"
    elif p_opposite < alpha:
        out["verdict"] = "contradicted"
    else:
        out["verdict"] = "not significant"
    return out


def unpaired(a: Sequence[float], b: Sequence[float], claim: str, a_name: str, b_name: str,
             alpha: float = ALPHA) -> dict:  # fmt: skip
    """The claim "``a`` is larger than ``b``" for two independent samples of runs.

    Welch's t-test (unequal variances, Welch-Satterthwaite degrees of freedom), one-sided.
    Returns the keys of :func:`paired` (``n_runs`` as ``[len(a), len(b)]``) and ``df``.

    Raises
    ------
    ValueError
        If ``a`` or ``b`` is not 1-D, or holds NaN or inf.
    """

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim != 1 or b.ndim != 1:
        raise ValueError(f"a and b must be 1-D sequences, got {a.shape}, {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"{claim!r}: the per-run values contain NaN or inf")
    out = {"claim": claim, "a": a_name, "b": b_name, "n_runs": [int(a.size), int(b.size)],
           "mean_difference": float(a.mean() - b.mean()) if a.size and b.size else None,
           "se_difference": None, "t": None, "df": None, "p_value": None,
           "alpha": alpha}  # fmt: skip
    if a.size < 2 or b.size < 2:
        out["verdict"] = "too few runs"
        return out
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = float(math.sqrt(va + vb))
    if se > 0.0:  # Welch-Satterthwaite
        out["df"] = float((va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1)))
    return _t_test(out, out["mean_difference"], se, out["df"] or 1.0, alpha)


def best(values: Mapping[str, Sequence[float]], name: str, claim: str,
         alpha: float = ALPHA) -> dict:  # fmt: skip
    """The claim "``name`` gives the largest values", as paired tests against each other.

    ``"supported"`` when ``name`` beats every other candidate significantly,
    ``"contradicted"`` when some candidate beats it significantly, otherwise
    ``"not significant"``; ``comparisons`` holds each test of :func:`paired`.

    Raises
    ------
    ValueError
        If ``name`` is not among the candidates.
    """
    if name not in values:
        raise ValueError(f"{name!r} is not among the candidates {list(values)}")
    tests = [
        paired(values[name], values[other], f"{name} > {other}", name, other, alpha)
        for other in values
        if other != name
    ]
    verdicts = {t["verdict"] for t in tests}
    if "too few runs" in verdicts:
        verdict = "too few runs"
    elif "contradicted" in verdicts:
        verdict = "contradicted"
    elif verdicts == {"supported"}:
        verdict = "supported"
    else:
        verdict = "not significant"
    means = {k: float(np.mean(v)) for k, v in values.items()}
    return {"claim": claim, "candidate": name, "best_mean": max(means, key=means.get),
            "comparisons": tests, "alpha": alpha, "verdict": verdict}  # fmt: skip


# ------------------------------------------------------------------------- marks
def mark_best(errors: Mapping[str, Sequence[float]], alpha: float = ALPHA) -> dict[str, bool]:
    """The book's marks (bold face in §11.3's tables, circles in §6.3's curves): the method
    with the smallest mean and those comparable to it.

    Comparable means the two-sided two-sample *paired* t-test (runs paired: each run gives
    every method the same data) does not reject equal means at level ``alpha``. Two methods
    with identical values in every run are comparable; with fewer than 2 runs no test is
    possible and only the best mean (and exact ties with it) is marked. For
    higher-is-better numbers, pass them negated.

    A NaN marks a failed run of a method: its mean is over its other runs, and each test
    pairs only the runs where both methods have a value. A method with no value at all is
    not marked.

    Raises
    ------
    ValueError
        If the methods' values are not 1-D of one length.
    """
    from scipy import stats

    names = list(errors)
    arrays = {m: np.asarray(errors[m], dtype=float) for m in names}
    lengths = {a.shape for a in arrays.values()}
    if len(lengths) != 1 or len(next(iter(lengths))) != 1:
        raise ValueError(f"errors must be equal-length 1-D sequences, got shapes {lengths}")
    means = {m: float(np.nanmean(a)) for m, a in arrays.items() if np.any(np.isfinite(a))}
    if not means:
        return {m: False for m in names}
    lowest = min(means, key=lambda m: means[m])
    marks = {}
    for m in names:
        both = np.isfinite(arrays[m]) & np.isfinite(arrays[lowest])
        diff = arrays[m][both] - arrays[lowest][both]
        if m not in means:
            marks[m] = False
        elif m == lowest or (diff.size and np.all(diff == 0)):
            marks[m] = True
        elif diff.size < 2:
            marks[m] = False
        elif np.all(diff == diff[0]):
            marks[m] = False  # a constant non-zero difference: t is infinite
        else:
            p = float(stats.ttest_rel(arrays[m][both], arrays[lowest][both]).pvalue)
            marks[m] = bool(p >= alpha)
    return marks


# ----------------------------------------------------------------------- figures
def pyplot():
    """``matplotlib.pyplot`` on the Agg backend: experiments write figures to files and
    never open a window, so they run the same on a headless machine."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def errorbar(ax, x, mean, se, **style):
    """``mean +- se`` against ``x`` on the axes ``ax``, in the experiments' style (round
    markers of size 3, caps of 2 points); ``style`` adds or overrides matplotlib keywords."""
    return ax.errorbar(x, mean, yerr=se, **{"marker": "o", "ms": 3, "capsize": 2, **style})


def save_figure(fig, path: pathlib.Path, dpi: int = 120, *, tight: bool = True):
    """Lay out ``fig`` (unless ``tight`` is false), write it to ``path`` and close it.

    Returns ``path``, so that a plot function can end with ``return [save_figure(...)]``.
    """
    import matplotlib.pyplot as plt

    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
