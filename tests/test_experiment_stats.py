"""The book's claims tested on paired runs (statrl_drake.experiments._claims)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from statrl_drake.experiments import _claims


def test_paired_matches_scipy_one_sided_paired_t_test():
    rng = np.random.default_rng(0)
    b = rng.standard_normal(10)
    a = b + 0.5 + 0.5 * rng.standard_normal(10)
    out = _claims.paired(a, b, "a beats b", "a", "b")
    ref = stats.ttest_rel(a, b, alternative="greater")
    assert out["t"] == pytest.approx(ref.statistic, rel=1e-12)
    assert out["p_value"] == pytest.approx(ref.pvalue, rel=1e-10)
    assert out["mean_difference"] == pytest.approx(np.mean(a - b))
    assert ref.pvalue < 0.05 and out["n_runs"] == 10 and out["verdict"] == "supported"
    weak = _claims.paired(b + 0.1 * (a - b), b, "", "a", "b")
    assert weak["p_value"] == pytest.approx(
        stats.ttest_rel(b + 0.1 * (a - b), b, alternative="greater").pvalue, rel=1e-10
    )


def test_paired_verdicts():
    rng = np.random.default_rng(1)
    base = rng.standard_normal(12)
    noise = 0.1 * rng.standard_normal(12)
    assert _claims.paired(base + 1 + noise, base, "", "a", "b")["verdict"] == "supported"
    assert _claims.paired(base - 1 + noise, base, "", "a", "b")["verdict"] == "contradicted"
    assert _claims.paired(base + noise, base, "", "a", "b")["verdict"] == "not significant"
    assert _claims.paired([1.0], [0.0], "", "a", "b")["verdict"] == "too few runs"
    constant = _claims.paired([3.0, 4.0, 5.0], [1.0, 2.0, 3.0], "", "a", "b")
    assert constant["verdict"] == "supported" and constant["t"] is None
    with pytest.raises(ValueError, match="NaN"):
        _claims.paired([1.0, np.nan], [0.0, 0.0], "c", "a", "b")
    with pytest.raises(ValueError, match="equal-length"):
        _claims.paired([1.0, 2.0], [0.0], "c", "a", "b")


def test_best_needs_every_comparison():
    rng = np.random.default_rng(2)
    base = rng.standard_normal(10)
    n = 0.05 * rng.standard_normal((3, 10))
    values = {"5x10": base + 1 + n[0], "1x50": base + n[1], "10x5": base + 0.98 + n[2]}
    out = _claims.best(values, "5x10", "5x10 is best")
    assert out["best_mean"] == "5x10" and len(out["comparisons"]) == 2
    assert out["verdict"] == "not significant"  # 10x5 is within the noise
    assert _claims.best(values, "1x50", "")["verdict"] == "contradicted"
    values["10x5"] = base - 1
    assert _claims.best(values, "5x10", "")["verdict"] == "supported"
    with pytest.raises(ValueError, match="candidates"):
        _claims.best(values, "2x25", "")
