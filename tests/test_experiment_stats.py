"""The experiments' shared statistics (statrl_drake.experiments.stats): mean and standard
error, the claims' one-sided t-tests, figure saving."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from statrl_drake.experiments.stats import best, mean_se, paired, save_figure


def test_paired_matches_scipy_one_sided_paired_t_test():
    rng = np.random.default_rng(0)
    b = rng.standard_normal(10)
    a = b + 0.5 + 0.5 * rng.standard_normal(10)
    out = paired(a, b, "a beats b", "a", "b")
    ref = stats.ttest_rel(a, b, alternative="greater")
    assert out["t"] == pytest.approx(ref.statistic, rel=1e-12)
    assert out["p_value"] == pytest.approx(ref.pvalue, rel=1e-10)
    assert out["mean_difference"] == pytest.approx(np.mean(a - b))
    assert ref.pvalue < 0.05 and out["n_runs"] == 10 and out["verdict"] == "supported"
    weak = paired(b + 0.1 * (a - b), b, "", "a", "b")
    assert weak["p_value"] == pytest.approx(
        stats.ttest_rel(b + 0.1 * (a - b), b, alternative="greater").pvalue, rel=1e-10
    )


def test_paired_verdicts():
    rng = np.random.default_rng(1)
    base = rng.standard_normal(12)
    noise = 0.1 * rng.standard_normal(12)
    assert paired(base + 1 + noise, base, "", "a", "b")["verdict"] == "supported"
    assert paired(base - 1 + noise, base, "", "a", "b")["verdict"] == "contradicted"
    assert paired(base + noise, base, "", "a", "b")["verdict"] == "not significant"
    assert paired([1.0], [0.0], "", "a", "b")["verdict"] == "too few runs"
    constant = paired([3.0, 4.0, 5.0], [1.0, 2.0, 3.0], "", "a", "b")
    assert constant["verdict"] == "supported" and constant["t"] is None
    with pytest.raises(ValueError, match="NaN"):
        paired([1.0, np.nan], [0.0, 0.0], "c", "a", "b")
    with pytest.raises(ValueError, match="equal-length"):
        paired([1.0, 2.0], [0.0], "c", "a", "b")


def test_best_needs_every_comparison():
    rng = np.random.default_rng(2)
    base = rng.standard_normal(10)
    n = 0.05 * rng.standard_normal((3, 10))
    values = {"5x10": base + 1 + n[0], "1x50": base + n[1], "10x5": base + 0.98 + n[2]}
    out = best(values, "5x10", "5x10 is best")
    assert out["best_mean"] == "5x10" and len(out["comparisons"]) == 2
    assert out["verdict"] == "not significant"  # 10x5 is within the noise
    assert best(values, "1x50", "")["verdict"] == "contradicted"
    values["10x5"] = base - 1
    assert best(values, "5x10", "")["verdict"] == "supported"
    with pytest.raises(ValueError, match="candidates"):
        best(values, "2x25", "")


def test_mean_se_is_the_mean_and_the_sample_sd_over_root_n():
    values = np.array([[1.0, 2.0], [3.0, 6.0], [5.0, 7.0]])
    mean, se = mean_se(values)
    np.testing.assert_allclose(mean, [3.0, 5.0])
    np.testing.assert_allclose(se, [2.0 / np.sqrt(3.0), np.sqrt(7.0) / np.sqrt(3.0)])
    m1, s1 = mean_se([2.0, 4.0])
    assert (m1, s1) == (3.0, 1.0) and type(m1) is float and type(s1) is float
    assert mean_se([5.0]) == (5.0, 0.0)
    np.testing.assert_array_equal(mean_se([[1.0, 2.0]])[1], [0.0, 0.0])
    with pytest.raises(ValueError, match="at least one run"):
        mean_se([])


def test_save_figure_writes_and_closes(tmp_path):
    from statrl_drake.experiments.stats import pyplot

    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    path = tmp_path / "f.png"
    assert save_figure(fig, path) == path
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(fig.number)
