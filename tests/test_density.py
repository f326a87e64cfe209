"""Conditional density estimators (book §10.1): closed forms checked by quadrature."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from scipy import integrate, stats
from threadpoolctl import threadpool_limits

from statrl_drake import density


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """Small matrices: multi-threaded BLAS on a busy machine is ~100x slower here."""
    with threadpool_limits(1):
        yield


REGISTRY = density.registered()
ESTIMATORS = sorted(REGISTRY)
"""Every registered estimator, by its registry name: the compliance tests below run on each
(a class that is not registered fails ``test_every_estimator_is_registered``; one without a
small configuration in ``_SMALL`` fails ``test_every_registered_estimator_is_configured``)."""


def _bimodal(rng, n):
    """y = x + N(0, .3^2) or x - 3 + N(0, .3^2) with probability 1/2 each."""
    x = rng.uniform(-2.0, 2.0, (n, 1))
    shift = np.where(rng.random((n, 1)) < 0.5, 0.0, -3.0)
    return x, x + shift + 0.3 * rng.standard_normal((n, 1))


def _bimodal_logpdf(x, y):
    comp = [stats.norm.logpdf(y, x + s, 0.3) for s in (0.0, -3.0)]
    return (np.logaddexp(*comp) - np.log(2.0)).ravel()


def _linear_2d(rng, n):
    """2-D output: y = (x1 + x2, x1 - x2) / 2 + N(0, .2^2 I)."""
    x = rng.standard_normal((n, 2))
    y = np.c_[x.sum(1), x[:, 0] - x[:, 1]] / 2 + 0.2 * rng.standard_normal((n, 2))
    return x, y


def _lscde(random_state=0):
    return density.LSCDE(n_centers=60, lams=[1e-2, 1e-1, 1.0], random_state=random_state)


_SMALL = {
    "lscde": _lscde,
    "eps_kde": lambda random_state=0: density.EpsNeighbourKDE(random_state=random_state),
    "gp": lambda random_state=0: density.GaussianProcessModel(random_state=random_state),
    "ensemble": lambda random_state=0: density.BootstrapEnsemble(
        density.LSCDE(n_centers=40, lams=[0.1]), n_members=3, random_state=random_state
    ),
    # the bandwidth rule that is fast at these sizes (likelihood CV takes seconds)
    "statsmodels_kde": lambda random_state=0: REGISTRY["statsmodels_kde"](bw="normal_reference"),
    "fit_on_subsample": lambda random_state=0: density.FitOnSubsample(
        _lscde(random_state), n_samples=100, random_state=random_state
    ),
    "in_units": lambda random_state=0: density.InUnits(_lscde(random_state), 180 / np.pi),
}
"""A small, fast configuration of every registered estimator (``random_state`` seeds all
of its randomness)."""

_DETERMINISTIC = {"statsmodels_kde"}
"""Registered estimators that draw no random numbers in ``fit`` (no ``random_state``)."""
_NO_CDE_ERROR = {"ensemble"}
"""Registered estimators without Table 11.1's squared-loss error: the integral of the square
of a mixture of members has no closed form from the members' own."""


def _make(name, random_state=0):
    return _SMALL[name](random_state=random_state)


def test_every_registered_estimator_is_configured():
    assert set(_SMALL) == set(REGISTRY), "give every registered estimator a _SMALL entry"


def test_every_estimator_is_registered():
    """Every public conditional density estimator class defined in statrl_drake.density
    (a DensityMixin subclass) is in the registry, and every registered class that can be
    saved is in io.CLASSES under its own module."""
    import importlib
    import pkgutil

    from statrl_drake import io
    from statrl_drake.density.base import DensityMixin

    found = set()
    for info in pkgutil.iter_modules(density.__path__):
        module = importlib.import_module(f"statrl_drake.density.{info.name}")
        for value in vars(module).values():
            if (
                isinstance(value, type)
                and issubclass(value, DensityMixin)
                and value is not DensityMixin
                and value.__module__ == module.__name__
                and not value.__name__.startswith("_")
            ):
                found.add(value)
    assert found == set(REGISTRY.values())
    for cls in REGISTRY.values():
        if issubclass(cls, io.Saveable):
            assert io.CLASSES[cls.__name__] == cls.__module__
    assert {"LSCDE", "EpsNeighbourKDE", "GaussianProcessModel", "BootstrapEnsemble"} <= set(
        io.CLASSES
    )


def test_make_estimator_builds_by_name_and_names_the_choices():
    est = density.make_estimator("lscde", n_centers=7, random_state=2)
    assert type(est) is density.LSCDE and (est.n_centers, est.random_state) == (7, 2)
    assert not hasattr(est, "alpha_")
    with pytest.raises(ValueError, match="unknown estimator 'lscdee'; registered: .*eps_kde"):
        density.make_estimator("lscdee")
    with pytest.raises(TypeError):
        density.make_estimator("gp", n_centers=3)


# ----------------------------------------------------------------------- LSCDE
@pytest.fixture(scope="module")
def bimodal_fit():
    rng = np.random.default_rng(1)
    x, y = _bimodal(rng, 300)
    return density.LSCDE(n_centers=100, random_state=0).fit(x, y), rng


def test_lscde_normaliser_integrates_to_one_1d(bimodal_fit):
    est, _ = bimodal_fit
    for x0 in (-1.5, 0.0, 0.7, 5.0):  # 5.0 lies outside the training range
        val, _ = integrate.quad(
            lambda t, x0=x0: np.exp(est.log_density([[x0]], [[t]]))[0], -15, 12, limit=200
        )
        assert val == pytest.approx(1.0, abs=1e-6)


def test_lscde_integrates_to_one_2d_output_and_nonnegative():
    rng = np.random.default_rng(2)
    x, y = _linear_2d(rng, 200)
    est = density.LSCDE(n_centers=60, sigma=0.5, lam=0.1, random_state=0).fit(x, y)
    g = np.linspace(-5, 5, 201)
    yy = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    for x0 in ([0.0, 0.0], [1.0, -0.5]):
        p = np.exp(est.log_density(np.tile(x0, (len(yy), 1)), yy))
        assert np.all(p >= 0)
        assert p.sum() * (g[1] - g[0]) ** 2 == pytest.approx(1.0, abs=1e-4)
    assert np.all(est.alpha_ >= 0)


def test_lscde_closed_form_matches_unnormalised_model():
    """p-hat = alpha^T phi / ((sqrt(2 pi) sigma)^dy alpha^T K_x), written out directly."""
    rng = np.random.default_rng(3)
    x, y = _linear_2d(rng, 100)
    est = density.LSCDE(n_centers=30, sigma=0.7, lam=0.05, random_state=0).fit(x, y)
    xq, yq = _linear_2d(rng, 7)
    xs = (xq - est.x_mean_) / est.x_scale_
    ys = (yq - est.y_mean_) / est.y_scale_
    s2 = est.sigma_**2
    kx = np.exp(-((xs[:, None] - est.centers_x_[None]) ** 2).sum(-1) / (2 * s2))
    ky = np.exp(-((ys[:, None] - est.centers_y_[None]) ** 2).sum(-1) / (2 * s2))
    num = (kx * ky) @ est.alpha_
    den = (np.sqrt(2 * np.pi) * est.sigma_) ** 2 * (kx @ est.alpha_)
    expected = np.log(num / den) - np.log(est.y_scale_).sum()
    np.testing.assert_allclose(est.log_density(xq, yq), expected, rtol=1e-10)


def test_lscde_u_matrix_matches_quadrature():
    """U-hat's analytic y-integral (sqrt(pi) sigma)^dy exp(-d^2 / (4 sigma^2)), dy = 1."""
    rng = np.random.default_rng(4)
    x, y = _bimodal(rng, 50)
    est = density.LSCDE(n_centers=5, sigma=0.4, lam=0.1, random_state=0).fit(x, y)
    u = est._u_matrix(np.ones((5, 5)), 0.4)
    v = est.centers_y_[:, 0]
    for a in range(5):
        for b in range(5):
            val, _ = integrate.quad(
                lambda t, a=a, b=b: np.exp(
                    -((t - v[a]) ** 2) / (2 * 0.16) - (t - v[b]) ** 2 / (2 * 0.16)
                ),
                -10,
                10,
            )
            assert u[a, b] == pytest.approx(val, rel=1e-8)


def test_lscde_lambda_path_equals_direct_solves():
    from statrl_drake.density.solvers import alpha_path as _alpha_path

    rng = np.random.default_rng(5)
    a = rng.standard_normal((20, 20))
    u, h = a @ a.T / 20, rng.random(20)
    short = [1e-3, 0.1, 2.0]  # Cholesky per lam
    long = list(np.logspace(-3, 0.3, 14))  # one eigh for the path
    for lams in (short, long):
        path = _alpha_path(u, h, lams)
        for j, lam in enumerate(lams):
            direct = np.maximum(0, np.linalg.solve(u + lam * np.eye(20), h))
            np.testing.assert_allclose(path[:, j], direct, atol=1e-9)
    # an ill-conditioned system is solved but warned about
    q = np.linalg.qr(a)[0]
    bad = q @ np.diag(np.logspace(0, -16, 20)) @ q.T
    with pytest.warns(RuntimeWarning, match="ill-conditioned"):
        assert np.all(np.isfinite(_alpha_path(bad, h, [1e-15], warn=True)))


@pytest.mark.parametrize("spread", ["clustered", "spread"])
def test_lscde_lambda_path_by_preconditioned_cg_equals_direct_solves(spread, monkeypatch):
    from statrl_drake.density import solvers

    rng = np.random.default_rng(6)
    b = solvers._CG_MIN_CENTRES
    q = np.linalg.qr(rng.standard_normal((b, b)))[0]
    # a kernel-like spectrum far from every lam (CG converges), or spread across them
    e = (
        np.logspace(3, -8, b)
        if spread == "spread"
        else np.r_[np.logspace(4, 2, 30), 1e-7 * np.ones(b - 30)]
    )
    u, h = (q * e) @ q.T, rng.random(b)
    u = (u + u.T) / 2
    lams = np.logspace(-3, 1, 9)
    calls = []
    real = solvers.cho_factor
    monkeypatch.setattr(solvers, "cho_factor", lambda *a, **k: calls.append(1) or real(*a, **k))
    path = solvers.alpha_path(u, h, lams)
    assert (len(calls) == 1) == (spread == "clustered")
    for j, lam in enumerate(lams):
        direct = q @ ((q.T @ h) / (e + lam))
        np.testing.assert_allclose(
            path[:, j], np.maximum(0, direct), rtol=0, atol=1e-9 * np.abs(direct).max()
        )


def test_lscde_recovers_bimodal_conditional(bimodal_fit):
    est, rng = bimodal_fit
    xt, yt = _bimodal(rng, 2000)
    ll = est.log_density(xt, yt).mean()
    # the best Gaussian conditional: linear mean, constant variance
    coef = np.polyfit(xt[:, 0], yt[:, 0], 1)
    resid = yt[:, 0] - np.polyval(coef, xt[:, 0])
    ll_gauss = stats.norm.logpdf(resid, 0, resid.std()).mean()
    ll_true = _bimodal_logpdf(xt, yt).mean()
    assert ll > ll_gauss + 0.5
    assert ll > ll_true - 0.25
    # half of the mass sits near each mode x and x - 3, almost none between them
    g = np.linspace(-7, 4, 2201)
    p = np.exp(est.log_density(np.full((g.size, 1), 0.5), g[:, None])) * (g[1] - g[0])
    assert p[np.abs(g - 0.5) < 0.8].sum() == pytest.approx(0.5, abs=0.1)
    assert p[np.abs(g + 2.5) < 0.8].sum() == pytest.approx(0.5, abs=0.1)
    assert p[np.abs(g + 1.0) < 0.4].sum() < 0.05


def test_lscde_cv_picks_sensible_sigma(bimodal_fit):
    est, _ = bimodal_fit
    grid = est.cv_losses_
    assert grid.shape == (9, 9)
    # the noise sd 0.3 is ~0.15 in standardised y units: a tiny or huge width must lose
    sd_y = est.y_scale_[0]
    assert 0.03 < est.sigma_ * sd_y < 0.6
    assert grid.min(axis=1)[-1] > grid.min() + 0.05


def test_lscde_cde_error_matches_numerical_integration(bimodal_fit):
    est, rng = bimodal_fit
    xt, yt = _bimodal(rng, 6)
    sq = [
        integrate.quad(
            lambda t, x0=x0: np.exp(2 * est.log_density([[x0]], [[t]]))[0],
            -15,
            12,
            limit=200,
        )[0]
        for x0 in xt[:, 0]
    ]
    expected = 0.5 * np.mean(sq) - np.exp(est.log_density(xt, yt)).mean()
    assert est.cde_error(xt, yt) == pytest.approx(expected, rel=1e-6)
    # lower is better: the truth is scored better than a shifted copy
    assert est.cde_error(xt, yt) < est.cde_error(xt, yt + 1.5)


def test_lscde_samples_match_density_ks(bimodal_fit):
    est, _ = bimodal_fit
    x0 = 0.3
    ys = est.sample(np.full((4000, 1), x0), np.random.default_rng(7))[:, 0]
    g = np.linspace(-12, 10, 20001)
    pdf = np.exp(est.log_density(np.full((g.size, 1), x0), g[:, None]))
    cdf = np.cumsum(pdf) * (g[1] - g[0])
    stat = stats.kstest(ys, lambda t: np.interp(t, g, cdf)).statistic
    assert stat < 0.03
    # samples are in original units: their moments are the density's moments
    dg = g[1] - g[0]
    mean = (g * pdf).sum() * dg
    sd = np.sqrt(((g - mean) ** 2 * pdf).sum() * dg)
    assert ys.mean() == pytest.approx(mean, abs=4 * sd / np.sqrt(ys.size))
    assert ys.std() == pytest.approx(sd, rel=0.05)


def test_lscde_pruned_prediction_equals_all_centres():
    """Dropping the alpha = 0 centres leaves the density unchanged (float64 path)."""
    rng = np.random.default_rng(15)
    x, y = _bimodal(rng, 200)
    est = density.LSCDE(n_centers=80, sigma=0.3, lam=1e-3, random_state=0).fit(x, y)
    assert 0 < est.active_.size < est.alpha_.size  # some centres were pruned
    np.testing.assert_array_equal(est.active_, np.flatnonzero(est.alpha_ > 0))
    xq, yq = _bimodal(rng, 50)
    xs = (xq - est.x_mean_) / est.x_scale_
    ys = (yq - est.y_mean_) / est.y_scale_
    s2 = est.sigma_**2
    kx = np.exp(-((xs[:, None] - est.centers_x_[None]) ** 2).sum(-1) / (2 * s2))
    ky = np.exp(-((ys[:, None] - est.centers_y_[None]) ** 2).sum(-1) / (2 * s2))
    full = np.log((kx * ky) @ est.alpha_ / (np.sqrt(2 * np.pi) * est.sigma_ * (kx @ est.alpha_)))
    np.testing.assert_allclose(
        est.log_density(xq, yq), full - np.log(est.y_scale_).sum(), rtol=1e-10, atol=1e-10
    )


def test_lscde_float32_sampler_follows_float64_weights():
    from statrl_drake.density._sampling import _draw_centres, _inverse_cdf

    rng = np.random.default_rng(16)
    x, y = _linear_2d(rng, 400)
    est = density.LSCDE(n_centers=300, sigma=0.4, lam=0.01, random_state=0).fit(x, y)
    xq = (_linear_2d(rng, 300)[0] - est.x_mean_) / est.x_scale_
    w64 = np.exp(est._log_weights(xq * est.x_scale_ + est.x_mean_))
    z = np.c_[xq, (xq**2).sum(1), np.ones(len(xq))].astype(np.float32) @ est.sample_coef_
    assert np.all(z[:, est.active_.size :] < -1e29)  # padding
    w32 = np.exp(z[:, : est.active_.size].astype(float))
    w32 /= w32.sum(1, keepdims=True)
    assert 0.5 * np.abs(w32 - w64).sum(1).max() < 1e-5
    # the two-level float32 draw inverts the float64 CDF except within rounding of an edge
    u = np.linspace(0.0005, 0.9995, len(xq))
    pick, lost = _draw_centres(xq, est.sample_coef_, est.active_.size, u)
    assert lost.size == 0
    exact = _inverse_cdf(w64, u * w64.sum(1))
    assert np.mean(pick == exact) > 0.99
    assert np.all(w64[np.arange(len(xq)), pick] > 0)


def test_lscde_sample_far_from_centres_and_reproducible():
    """Queries whose float32 weights underflow are redone in log space: finite, seeded."""
    rng = np.random.default_rng(17)
    x, y = _linear_2d(rng, 150)
    est = density.LSCDE(n_centers=50, sigma=0.5, lam=0.1, random_state=0).fit(x, y)
    xq = np.r_[x[:5], [[300.0, -200.0], [1e4, 1e4]]]
    a = est.sample(xq, np.random.default_rng(3))
    b = est.sample(xq, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    assert np.all(np.isfinite(a))
    # far away one centre dominates: the log-space weights pick it with probability ~1
    log_w = est._log_weights(xq[-2:])
    top = est.active_centers_y_[log_w.argmax(1)] * est.y_scale_ + est.y_mean_
    assert np.all(np.exp(log_w.max(1)) > 0.999)
    draws = np.array([est.sample(xq[-2:], np.random.default_rng(s)) for s in range(200)])
    spread = est.sigma_ * est.y_scale_
    assert np.all(np.abs(draws.mean(0) - top) < 4 * spread / np.sqrt(200) + 1e-9)


def test_lscde_bad_input_errors():
    rng = np.random.default_rng(8)
    x, y = _bimodal(rng, 20)
    est = density.LSCDE(n_centers=10)
    with pytest.raises(ValueError, match="NaN"):
        est.fit(np.r_[x[:-1], [[np.nan]]], y)
    with pytest.raises(ValueError, match="2-D"):
        est.fit(x[:, 0], y)
    with pytest.raises(ValueError, match="rows"):
        est.fit(x, y[:-1])
    with pytest.raises(ValueError, match="n_folds"):
        density.LSCDE(n_folds=5).fit(x[:3], y[:3])
    with pytest.raises(ValueError, match="sigma"):
        density.LSCDE(sigma=-1.0, lam=0.1).fit(x, y)
    with pytest.raises(RuntimeError, match="not fitted"):
        density.LSCDE().log_density(x, y)
    est = density.LSCDE(n_centers=10, sigma=0.5, lam=0.1).fit(x, y)
    with pytest.raises(ValueError, match=r"expected \(n, 1\)"):
        est.log_density(np.c_[x, x], y)
    with pytest.raises(ValueError, match="match X"):
        est.cde_error(x, y[:-2])
    with pytest.raises(ValueError, match="match X"):
        est.score(x, y[:-2])


# ------------------------------------------------------------- GP and eps-KDE
def test_gp_evidence_gradient_matches_finite_differences():
    from scipy.optimize import check_grad

    from statrl_drake.density.gp import _neg_log_evidence
    from statrl_drake.density.kernels import sq_dist

    rng = np.random.default_rng(20)
    x = rng.standard_normal((40, 2))
    y = np.sin(x[:, 0]) + 0.1 * rng.standard_normal(40)
    d2 = sq_dist(x, x)
    for theta in ([0.0, 0.0, np.log(0.1)], [0.5, -0.3, np.log(0.02)]):
        err = check_grad(
            lambda t: _neg_log_evidence(t, d2, y)[0],
            lambda t: _neg_log_evidence(t, d2, y)[1],
            np.array(theta),
        )
        assert err < 1e-4 * (1 + np.abs(_neg_log_evidence(np.array(theta), d2, y)[1]).max())


def test_gp_recovers_smooth_function_and_noise():
    rng = np.random.default_rng(21)
    x = rng.uniform(-3, 3, (200, 1))
    y = np.c_[np.sin(x[:, 0]), 2 * np.cos(x[:, 0])] + 0.1 * rng.standard_normal((200, 2))
    est = density.GaussianProcessModel(random_state=0).fit(x, y)
    xt = np.linspace(-2.5, 2.5, 50)[:, None]
    mean, var = est.predict(xt)
    np.testing.assert_allclose(mean, np.c_[np.sin(xt), 2 * np.cos(xt)], atol=0.08)
    np.testing.assert_allclose(np.sqrt(var), 0.1, rtol=0.3)


def test_eps_kde_is_local_kde():
    """With a radius covering everything, eps-KDE is the plain KDE of the outputs."""
    rng = np.random.default_rng(22)
    x, y = _bimodal(rng, 50)
    est = density.EpsNeighbourKDE(eps=1e3, h=0.2).fit(x, y)
    ys = (y - est.y_mean_) / est.y_scale_
    t = np.array([[0.3]])
    ts = (t - est.y_mean_) / est.y_scale_
    kde = stats.norm.pdf(ts[0, 0], ys[:, 0], 0.2).mean() / est.y_scale_[0]
    assert np.exp(est.log_density([[0.0]], t))[0] == pytest.approx(kde, rel=1e-10)


# ------------------------------------------------- compliance, all estimators
@pytest.mark.parametrize("name", ESTIMATORS)
def test_compliance_init_stores_only_and_fit_returns_self(name):
    cls = REGISTRY[name]
    est = _make(name)
    params = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    assert set(vars(est)) == set(params)
    deep = est.get_params(deep=True)
    assert name in _DETERMINISTIC or any(k.split("__")[-1] == "random_state" for k in deep)
    rng = np.random.default_rng(10)
    x, y = _linear_2d(rng, 120)
    assert est.fit(x, y) is est
    assert all(k.endswith("_") for k in set(vars(est)) - set(params))


@pytest.mark.parametrize("name", ESTIMATORS)
def test_compliance_integrates_to_one_and_shapes(name):
    rng = np.random.default_rng(11)
    x, y = _bimodal(rng, 150)
    est = _make(name).fit(x, y)
    g = np.linspace(-15, 12, 27001)  # step 1e-3, far below any fitted width
    for x0 in (-1.0, 0.4, 6.0):
        p = np.exp(est.log_density(np.full((g.size, 1), x0), g[:, None]))
        assert np.all(p >= 0)
        assert p.sum() * (g[1] - g[0]) == pytest.approx(1.0, abs=1e-5)
    xt, yt = _bimodal(rng, 13)
    assert est.log_density(xt, yt).shape == (13,)
    np.testing.assert_array_equal(est.score_samples(xt, yt), est.log_density(xt, yt))
    assert isinstance(est.score(xt, yt), float)
    # scikit-learn's convention: the mean log-likelihood, higher is better
    assert est.score(xt, yt) == pytest.approx(est.log_density(xt, yt).mean(), rel=1e-12)
    assert est.score(xt, yt) > est.score(xt, yt + 1.5)
    assert est.sample(xt, np.random.default_rng(0)).shape == (13, 1)
    x2, y2 = _linear_2d(rng, 100)
    est2 = _make(name).fit(x2, y2)
    assert est2.sample(x2[:9], np.random.default_rng(0)).shape == (9, 2)
    assert est2.log_density(x2[:9], y2[:9]).shape == (9,)


@pytest.mark.parametrize("name", ESTIMATORS)
def test_compliance_random_state_reproducible(name):
    rng = np.random.default_rng(12)
    x, y = _bimodal(rng, 120)
    a = _make(name, random_state=3).fit(x, y)
    b = _make(name, random_state=3).fit(x, y)
    np.testing.assert_array_equal(a.log_density(x, y), b.log_density(x, y))
    np.testing.assert_array_equal(
        a.sample(x, np.random.default_rng(1)), b.sample(x, np.random.default_rng(1))
    )
    # inputs are not mutated
    x0, y0 = x.copy(), y.copy()
    _make(name).fit(x, y)
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(y, y0)


@pytest.mark.parametrize("name", ESTIMATORS)
def test_compliance_cde_error_matches_quadrature(name):
    if name in _NO_CDE_ERROR:
        assert not hasattr(REGISTRY[name], "cde_error")
        return
    rng = np.random.default_rng(13)
    x, y = _bimodal(rng, 150)
    est = _make(name).fit(x, y)
    xt, yt = _bimodal(rng, 4)
    sq = [
        integrate.quad(
            lambda t, x0=x0: np.exp(2 * est.log_density([[x0]], [[t]]))[0],
            -15,
            12,
            limit=200,
        )[0]
        for x0 in xt[:, 0]
    ]
    expected = 0.5 * np.mean(sq) - np.exp(est.log_density(xt, yt)).mean()
    assert est.cde_error(xt, yt) == pytest.approx(expected, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("name", ESTIMATORS)
def test_compliance_bad_input(name):
    rng = np.random.default_rng(14)
    x, y = _bimodal(rng, 30)
    with pytest.raises(ValueError, match="NaN"):
        _make(name).fit(x, np.r_[y[:-1], [[np.inf]]])
    with pytest.raises(ValueError, match="rows"):
        _make(name).fit(x, y[:-1])


def test_lscde_cv_loss_choices():
    rng = np.random.default_rng(18)
    x, y = _bimodal(rng, 100)
    with pytest.raises(ValueError, match="cv_loss"):
        density.LSCDE(cv_loss="l1").fit(x, y)
    # an atom at y = 0 (30% of the outputs) pulls the squared loss to narrower widths
    y = np.where(rng.random((100, 1)) < 0.3, 0.0, y)
    sigmas = [0.05, 0.1, 0.2, 0.4]
    sq = density.LSCDE(60, sigmas=sigmas, lams=[0.1], cv_loss="squared", random_state=0)
    kl = density.LSCDE(60, sigmas=sigmas, lams=[0.1], cv_loss="kl", random_state=0)
    assert sq.fit(x, y).sigma_ < kl.fit(x, y).sigma_


# ------------------------------------------------------- LSCDE, separate widths
def test_lscde_separate_widths_equal_shared_at_equal_widths():
    rng = np.random.default_rng(5)
    x, y = _linear_2d(rng, 120)
    shared = density.LSCDE(n_centers=40, sigma=0.6, lam=0.05, random_state=0).fit(x, y)
    sep = density.LSCDE(
        n_centers=40, sigma=0.6, sigma_y=0.6, lam=0.05, widths="separate", random_state=0
    ).fit(x, y)
    xq, yq = _linear_2d(rng, 9)
    np.testing.assert_allclose(sep.log_density(xq, yq), shared.log_density(xq, yq), rtol=1e-12)
    np.testing.assert_array_equal(sep.sample(xq, 3), shared.sample(xq, 3))


def test_lscde_separate_widths_closed_form_and_normaliser():
    """p-hat = sum_l alpha_l K_x(sigma) K_y(sigma_y) / ((sqrt(2 pi) sigma_y) sum alpha K_x)."""
    rng = np.random.default_rng(6)
    x, y = _bimodal(rng, 150)
    est = density.LSCDE(
        n_centers=30, sigma=0.9, sigma_y=0.2, lam=0.05, widths="separate", random_state=0
    ).fit(x, y)
    assert (est.sigma_, est.sigma_y_) == (0.9, 0.2)
    xq = np.array([[-1.0], [0.3], [1.7]])
    g = np.linspace(-9, 6, 3001)
    for xi in xq:
        p = np.exp(est.log_density(np.repeat(xi[None], g.size, 0), g[:, None]))
        assert p.sum() * (g[1] - g[0]) == pytest.approx(1.0, abs=1e-4)
    xs = (xq - est.x_mean_) / est.x_scale_
    yq = np.array([[-0.5], [0.0], [-2.0]])
    ys = (yq - est.y_mean_) / est.y_scale_
    kx = np.exp(-((xs - est.centers_x_.T) ** 2) / (2 * 0.81))
    ky = np.exp(-((ys - est.centers_y_.T) ** 2) / (2 * 0.04))
    expected = np.log(((kx * ky) @ est.alpha_) / (np.sqrt(2 * np.pi) * 0.2 * (kx @ est.alpha_)))
    np.testing.assert_allclose(
        est.log_density(xq, yq), expected - np.log(est.y_scale_).sum(), rtol=1e-10
    )


def test_lscde_separate_widths_cv_widens_x_and_beats_shared_held_out():
    """Six inputs, one of which sets a narrow output: a shared width must stay narrow for
    ``y`` and so sparse in ``x``; a separate input width can be wider."""
    rng = np.random.default_rng(7)

    def draw(n):
        x = rng.standard_normal((n, 6))
        return x, 0.5 * x[:, :1] + 0.05 * rng.standard_normal((n, 1))

    x, y = draw(400)
    xt, yt = draw(2000)
    kw = dict(n_centers=150, lams=[1e-3, 1e-2, 1e-1], random_state=0)
    shared = density.LSCDE(**kw).fit(x, y)
    sep = density.LSCDE(widths="separate", **kw).fit(x, y)
    assert sep.cv_losses_.shape == (9, 9, 3)
    assert sep.sigma_y_ < shared.sigma_ < sep.sigma_
    assert sep.cv_losses_.min() < shared.cv_losses_.min()
    assert sep.log_density(xt, yt).mean() > shared.log_density(xt, yt).mean()


def test_lscde_separate_widths_bad_input():
    x, y = _bimodal(np.random.default_rng(0), 30)
    with pytest.raises(ValueError, match="widths"):
        density.LSCDE(widths="both").fit(x, y)
    with pytest.raises(ValueError, match="separate"):
        density.LSCDE(sigma_y=0.3).fit(x, y)
    with pytest.raises(ValueError, match="sigma_y"):
        density.LSCDE(widths="separate", sigma_y=-1.0, n_centers=10).fit(x, y)


def test_lscde_unstandardised_fit_changes_with_units_through_lam_only():
    """Without standardisation a common unit factor ``c`` (rad -> deg) scales the widths by
    ``c`` and U-hat by ``c^dy``: the fit is the same density (in the new units) when
    ``lam`` is scaled by ``c^dy`` too, and a different one with the same ``lam``."""
    rng = np.random.default_rng(8)
    x, y = _linear_2d(rng, 150)
    xq, yq = _linear_2d(rng, 20)
    kw = dict(n_centers=50, standardize=False, random_state=0)
    rad = density.LSCDE(lam=0.05, **kw).fit(x, y)
    c = 180 / np.pi
    deg = density.LSCDE(lam=0.05 * c**2, **kw).fit(c * x, c * y)
    assert deg.sigma_ == pytest.approx(c * rad.sigma_, rel=1e-12)
    np.testing.assert_array_equal(rad.x_mean_, 0.0)
    np.testing.assert_allclose(
        deg.log_density(c * xq, c * yq), rad.log_density(xq, yq) - 2 * np.log(c), atol=1e-8
    )
    same_lam = density.LSCDE(lam=0.05, **kw).fit(c * x, c * y)
    assert not np.allclose(
        same_lam.log_density(c * xq, c * yq), rad.log_density(xq, yq) - 2 * np.log(c)
    )


def test_kernels_in_place_are_the_one_line_forms_bit_for_bit():
    from statrl_drake.density.kernels import log_gauss_kernel, sq_dist

    rng = np.random.default_rng(21)
    a, b = rng.standard_normal((70, 9)) * 3, rng.standard_normal((40, 9))
    for a_, b_ in ((a, b), (a[:, ::2], b[:, ::2]), (np.asfortranarray(a), b[::2])):
        one_line = np.maximum(
            (a_**2).sum(1)[:, None] + (b_**2).sum(1)[None, :] - 2.0 * a_ @ b_.T, 0.0
        )
        np.testing.assert_array_equal(sq_dist(a_, b_), one_line)
        for sigma in (0.05, 0.7, 12.0):
            np.testing.assert_array_equal(
                log_gauss_kernel(a_, b_, sigma), -one_line / (2.0 * sigma**2)
            )


@pytest.mark.parametrize("cv_loss", ["kl", "squared"])
def test_lscde_batched_cv_criterion_equals_the_per_lam_one(cv_loss, monkeypatch):
    from statrl_drake.density import lscde

    rng = np.random.default_rng(22)
    x, y = _linear_2d(rng, 150)
    kw = dict(n_centers=50, cv_loss=cv_loss, lams=[1e-3, 1e-2, 0.1, 1.0], random_state=0)
    per_lam = density.LSCDE(**kw).fit(x, y)
    monkeypatch.setattr(lscde, "_BATCHED_CRITERION_MIN_CENTRES", 1)
    batched = density.LSCDE(**kw).fit(x, y)
    np.testing.assert_allclose(batched.cv_losses_, per_lam.cv_losses_, rtol=1e-11)
    assert (batched.sigma_, batched.lam_) == (per_lam.sigma_, per_lam.lam_)
