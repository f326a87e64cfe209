"""The book's bold face in Tables 11.1 and 11.2 (§11.3): best mean and the methods a paired
t-test cannot tell from it."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


# ----------------------------------------------------------------------- the t-test
def mark_best(errors: dict[str, Sequence[float]], alpha: float = 0.05) -> dict[str, bool]:
    """The book's bold face: the method with the smallest mean and those comparable to it.

    Comparable means the two-sided two-sample *paired* t-test (runs paired: each run fits
    every method on the same split) does not reject equal means at level ``alpha``. Two
    methods with identical errors in every run are comparable; with fewer than 2 runs no
    test is possible and only the best mean (and exact ties with it) is marked.

    A NaN marks a failed run of a method: its mean is over its other runs, and each test
    pairs only the runs where both methods have a value. A method with no value at all is
    not marked.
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
    best = min(means, key=lambda m: means[m])
    marks = {}
    for m in names:
        both = np.isfinite(arrays[m]) & np.isfinite(arrays[best])
        diff = arrays[m][both] - arrays[best][both]
        if m not in means:
            marks[m] = False
        elif m == best or (diff.size and np.all(diff == 0)):
            marks[m] = True
        elif diff.size < 2:
            marks[m] = False
        elif np.all(diff == diff[0]):
            marks[m] = False  # a constant non-zero difference: t is infinite
        else:
            p = float(stats.ttest_rel(arrays[m][both], arrays[best][both]).pvalue)
            marks[m] = bool(p >= alpha)
    return marks
