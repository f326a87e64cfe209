"""The book's claims about an experiment, tested on its runs.

Each claim compares per-run numbers paired by run (every run of a figure gives all its
methods the same seed, initial prior and, for M-PGPE, data), with a one-sided paired
t-test of the claimed direction:

- :func:`paired` -- "A beats B": ``d_i = a_i - b_i``, ``t = mean(d) / se(d)`` with ``n - 1``
  degrees of freedom, ``p = P(T >= t)``.
- :func:`best` -- "A is the best of these": ``A`` against each other candidate.
- :func:`unpaired` -- "A is larger than B" for runs that share nothing (different seeds, as
  a method in two environments): Welch's t-test, one-sided.

Verdicts: ``"supported"`` (the claimed direction is significant at ``alpha``),
``"contradicted"`` (the opposite direction is), ``"not significant"`` (neither), or
``"too few runs"`` (fewer than 2). A verdict is about these runs at this level only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

ALPHA = 0.05
"""Level of every one-sided test."""


def paired(a: Sequence[float], b: Sequence[float], claim: str, a_name: str, b_name: str,
           alpha: float = ALPHA) -> dict:  # fmt: skip
    """The claim "``a`` is larger than ``b``", tested on runs paired by index.

    Returns ``claim``, the names, ``n_runs``, ``mean_difference`` (``a - b``) and its
    standard error, ``t``, the one-sided ``p_value`` of the claimed direction, ``alpha``
    and ``verdict``. ``t`` and ``p_value`` are ``None`` for fewer than 2 runs; for a
    constant non-zero difference ``t`` is ``None`` and ``p_value`` is 0 or 1.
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
