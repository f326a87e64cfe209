"""statsmodels' conditional KDE as an outside reference: our evaluation equals its pdf."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate
from statsmodels.nonparametric.kernel_density import KDEMultivariateConditional

from statrl_drake.density.peers import StatsmodelsConditionalKDE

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
