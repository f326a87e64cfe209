"""statsmodels' conditional KDE as an outside reference: our evaluation equals its pdf."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate
from statsmodels.nonparametric._kernel_base import gpke
from statsmodels.nonparametric.kernel_density import KDEMultivariateConditional

from statrl_drake.density.peers import StatsmodelsConditionalKDE, scaled_sq_dist

# statsmodels' bandwidth search warns about a pandas helper's future random default
pytestmark = pytest.mark.filterwarnings("ignore:.*entropy initialized:FutureWarning")


def _data(n=60, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 2)) * [1.0, 5.0]
    y = np.column_stack([x[:, 0] + 0.3 * rng.normal(size=n), rng.gamma(2.0, size=n)])
    return x, y


def test_log_density_equals_statsmodels_pdf():
    x, y = _data()
    bw = np.array([0.4, 0.7, 0.5, 0.9])  # outputs first, standardised units
    ours = StatsmodelsConditionalKDE(bw=bw).fit(x, y)
    xs, ys = (x - ours.x_mean_) / ours.x_scale_, (y - ours.y_mean_) / ours.y_scale_
    ref = KDEMultivariateConditional(
        endog=[ys[:, 0], ys[:, 1]], exog=[xs[:, 0], xs[:, 1]], dep_type="cc", indep_type="cc", bw=bw
    )
    rng = np.random.default_rng(1)
    qx, qy = rng.normal(size=(7, 2)) * [1.0, 5.0], rng.normal(size=(7, 2)) + 1.0
    qxs, qys = (qx - ours.x_mean_) / ours.x_scale_, (qy - ours.y_mean_) / ours.y_scale_
    expected = np.log(ref.pdf(endog_predict=qys, exog_predict=qxs)) - np.log(ours.y_scale_).sum()
    np.testing.assert_allclose(ours.log_density(qx, qy), expected, rtol=1e-10)


def test_cv_ml_bandwidths_are_statsmodels_and_score_matches_quadrature():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(50, 1))
    y = x + 0.3 * rng.normal(size=(50, 1))
    model = StatsmodelsConditionalKDE().fit(x, y)
    xs, ys = (x - model.x_mean_) / model.x_scale_, (y - model.y_mean_) / model.y_scale_
    ref = KDEMultivariateConditional(endog=[ys[:, 0]], exog=[xs[:, 0]], dep_type="c",
                                     indep_type="c", bw="cv_ml")  # fmt: skip
    np.testing.assert_allclose(np.r_[model.bw_y_, model.bw_x_], ref.bw, rtol=1e-6)
    qx, qy = rng.normal(size=(4, 1)), rng.normal(size=(4, 1))
    sq = [
        integrate.quad(lambda t, xi=xi: np.exp(model.log_density([xi], [[t]]))[0] ** 2, -8, 8,
                       limit=200)[0]
        for xi in qx
    ]  # fmt: skip
    expected = 0.5 * np.mean(sq) - np.mean(np.exp(model.log_density(qx, qy)))
    assert model.cde_error(qx, qy) == pytest.approx(expected, rel=1e-6)
    assert model.sample(qx, rng=0).shape == (4, 1)


def _raw_scale(A):
    """Per-column standard deviation, 1 for a constant column (the package's convention)."""
    sd = np.asarray(A, dtype=float).std(axis=0)
    return np.where(sd > 0, sd, 1.0)


def _reference(x, y, bw):
    """statsmodels' estimator on the raw data at bandwidths ``bw`` (standardised units)."""
    bw_raw = bw * np.r_[_raw_scale(y), _raw_scale(x)]
    dy, dx = y.shape[1], x.shape[1]
    ref = KDEMultivariateConditional(
        endog=[y[:, j] for j in range(dy)],
        exog=[x[:, k] for k in range(dx)],
        dep_type="c" * dy,
        indep_type="c" * dx,
        bw=bw_raw,
    )
    return ref, bw_raw


def _case(name):
    """(x, y, bw, queries): a data set, bandwidths (outputs first) and extra query points.

    The queries keep statsmodels' pdf positive: with a bandwidth at its ``1e-10`` floor an
    input value no training sample shares has every kernel weight underflow (0 / 0).
    """
    rng = np.random.default_rng(10)
    n = 60
    if name == "well_conditioned":
        x, y = _data(n, seed=3)
        bw = np.array([0.35, 0.6, 0.45, 0.8])
        qx = rng.normal(size=(9, 2)) * [1.0, 5.0]
        qy = np.column_stack([qx[:, 0], rng.gamma(2.0, size=9)])
    elif name == "constant_input":
        # 3.7 is not a binary fraction: its column's computed deviation is ~2e-15, not 0,
        # so the package scales it by that (the column at 0 is scaled by 1)
        x = np.column_stack([rng.normal(size=n), np.full(n, 3.7), np.zeros(n)])
        y = x[:, :1] + 0.3 * rng.normal(size=(n, 1))
        bw = np.array([0.4, 0.5, 0.5, 0.5])
        qx = np.column_stack([rng.normal(size=9), np.full(9, 3.7), 0.2 * rng.normal(size=9)])
        qy = qx[:, :1] + 0.3 * rng.normal(size=(9, 1))
    elif name == "near_constant_input":
        # a discrete input (mostly 0, a few 1s and 2s) whose bandwidth is statsmodels' floor
        flag = np.zeros(n)
        flag[rng.choice(n, 9, replace=False)] = [1.0] * 6 + [2.0] * 3
        x = np.column_stack([rng.normal(size=n), flag, rng.normal(size=n)])
        y = x[:, :1] + 2.0 * flag[:, None] + 0.3 * rng.normal(size=(n, 1))
        bw = np.array([0.3, 0.5, 1e-10, 0.7])
        qx = np.column_stack(
            [rng.normal(size=9), rng.choice([0.0, 1.0, 2.0], 9), rng.normal(size=9)]
        )
        qy = qx[:, :1] + 2.0 * qx[:, 1:2] + 0.3 * rng.normal(size=(9, 1))
    elif name == "wildly_scaled_input":
        x = np.column_stack([rng.normal(size=n), 1e6 * rng.normal(size=n) + 3e6])
        y = x[:, :1] + (x[:, 1:] - 3e6) / 1e6 + 0.3 * rng.normal(size=(n, 1))
        bw = np.array([0.4, 0.5, 0.6])
        qx = np.column_stack([rng.normal(size=9), 1e6 * rng.normal(size=9) + 3e6])
        qy = qx[:, :1] + (qx[:, 1:] - 3e6) / 1e6 + 0.3 * rng.normal(size=(9, 1))
    elif name == "tied_output_at_floor":
        # whole-number outputs with the output bandwidth at the floor: the pdf is ~1e10
        x = rng.normal(size=(n, 2))
        y = np.round(2.0 * x[:, :1] + rng.normal(size=(n, 1)))
        bw = np.array([1e-10, 0.5, 0.6])
        pick = rng.choice(n, 9)
        qx, qy = x[pick] + 0.2 * rng.normal(size=(9, 2)), y[pick]
    else:
        raise ValueError(name)
    return x, y, bw, np.vstack([x, qx]), np.vstack([y, qy])


CASES = [
    "well_conditioned",
    "constant_input",
    "near_constant_input",
    "wildly_scaled_input",
    "tied_output_at_floor",
]


@pytest.mark.parametrize("name", CASES)
def test_log_density_equals_statsmodels_pdf_on_every_point(name):
    """Every training point and further queries: log p-hat within 1e-10 of statsmodels'."""
    x, y, bw, qx, qy = _case(name)
    ours = StatsmodelsConditionalKDE(bw=bw).fit(x, y)
    ref, _ = _reference(x, y, bw)
    expected = np.log(ref.pdf(endog_predict=qy, exog_predict=qx))
    assert np.all(np.isfinite(expected))
    np.testing.assert_allclose(ours.log_density(qx, qy), expected, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.score_samples(qx, qy), expected, rtol=0, atol=1e-10)


def test_constant_inputs_drop_out():
    """A constant input multiplies every kernel weight by the same factor, so the estimate
    is statsmodels' without it, also at queries off the constant (statsmodels' own pdf is
    0 / 0 there for the column at 3.7, whose bandwidth in raw units is ~1e-15)."""
    x, y, bw, qx, qy = _case("constant_input")
    shifted = qx.copy()
    shifted[:, 1] += np.linspace(-1.0, 1.0, len(qx))
    ours = StatsmodelsConditionalKDE(bw=bw).fit(x, y)
    ref, _ = _reference(x[:, :1], y, bw[:2])
    for q in (qx, shifted):
        expected = np.log(ref.pdf(endog_predict=qy, exog_predict=q[:, :1]))
        np.testing.assert_allclose(ours.log_density(q, qy), expected, rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", ["near_constant_input", "wildly_scaled_input"])
def test_cde_error_equals_statsmodels_pdf_integrated(name):
    """Table 11.1's error from statsmodels' pdf: ∫ pdf^2 dy on a fine grid (trapezoid)."""
    x, y, bw, qx, qy = _case(name)
    qx, qy = qx[-3:], qy[-3:]  # statsmodels' pdf takes ~1 ms a grid point
    ours = StatsmodelsConditionalKDE(bw=bw).fit(x, y)
    ref, _ = _reference(x, y, bw)
    grid = np.linspace(y.min() - 8.0 * y.std(), y.max() + 8.0 * y.std(), 1501)
    sq = [
        np.trapezoid(
            ref.pdf(endog_predict=grid[:, None], exog_predict=np.tile(xi, (grid.size, 1))) ** 2,
            grid,
        )
        for xi in qx
    ]
    dens = ref.pdf(endog_predict=qy, exog_predict=qx)
    expected = 0.5 * np.mean(sq) - np.mean(dens)
    assert ours.cde_error(qx, qy) == pytest.approx(expected, rel=1e-9)


def test_sample_draws_components_with_statsmodels_weights():
    """Draws at one query: the training sample each came from, counted, against the
    normalised kernel products of statsmodels' ``gpke`` (5 binomial standard errors)."""
    x, y, bw, _, _ = _case("near_constant_input")
    bw[0] = 1e-4  # narrow outputs, so each draw names its component
    ours = StatsmodelsConditionalKDE(bw=bw).fit(x, y)
    _, bw_raw = _reference(x, y, bw)
    query = np.array([0.3, 1.0, -0.2])  # the input of the six training samples with a 1
    k = gpke(bw_raw[1:], data=x, data_predict=query, var_type="ccc", tosum=False)
    p = k / k.sum()
    assert np.count_nonzero(p > 1e-6) > 2  # several components in play
    n_draws = 20_000
    draws = ours.sample(np.tile(query, (n_draws, 1)), rng=4)
    component = np.abs(draws - y[:, 0][None, :]).argmin(axis=1)
    freq = np.bincount(component, minlength=len(y)) / n_draws
    np.testing.assert_array_less(np.abs(freq - p), 5.0 * np.sqrt(p * (1 - p) / n_draws) + 1e-9)


def test_scaled_sq_dist_is_exact_and_chunked():
    """Tied coordinates at a tiny scale give exactly 0; blocks of rows change nothing."""
    rng = np.random.default_rng(5)
    a = np.column_stack([rng.normal(size=40), rng.choice([0.0, 1.0], 40)])
    b = np.column_stack([rng.normal(size=30), rng.choice([0.0, 1.0], 30)])
    scale = np.array([0.7, 1e-10])
    full = scaled_sq_dist(a, b, scale)
    tied = a[:, None, 1] == b[None, :, 1]
    expected = ((a[:, None, 0] - b[None, :, 0]) / 0.7) ** 2
    np.testing.assert_allclose(full[tied], expected[tied], rtol=1e-14)
    assert np.all(full[~tied] >= 1e20)
    np.testing.assert_array_equal(scaled_sq_dist(a, b, scale, max_elements=7), full)
    # relative: a constant per row away, and 0 on a coordinate where all of b agree
    rel = scaled_sq_dist(a, b, scale, relative=True)
    assert np.all(tied.any(axis=1))  # every row's minimum on the flag coordinate is 0
    shifted = expected - expected.min(axis=1, keepdims=True)
    np.testing.assert_allclose(rel[tied], shifted[tied], rtol=1e-12, atol=1e-12)
    const = scaled_sq_dist(a[:, :1] + 5.0, np.zeros((30, 1)), np.array([1e-15]), relative=True)
    np.testing.assert_array_equal(const, 0.0)
