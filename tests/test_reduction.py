"""SCE / SMI dimension reduction (book §11.2): gradient, manifold, recovery, composition."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from statrl_drake.density import LSCDE, EpsNeighbourKDE
from statrl_drake.density.kernels import (
    log_mixture_density,
    log_mixture_weights,
    mixture_criterion,
    sq_dist,
)
from statrl_drake.model_based import ModelEnv, UniformBoxPolicy
from statrl_drake.reduction import (
    FixedProjection,
    ReducedDensity,
    SCEReducer,
    SMIReducer,
    SubspaceCriterion,
    subspace_error,
)
from statrl_drake.reduction.grassmann import (
    complement,
    geodesic,
    geodesic_line_search,
    natural_gradient,
    random_projection,
)
from statrl_drake.reduction.selection import heldout_lscde, heldout_lscde_nll

REDUCERS = [SCEReducer, SMIReducer]
FAST = dict(n_restarts=2, n_centers=60, sigma_factors=np.logspace(-1.5, 0, 5), lams=[1e-2, 1e-1, 1])


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(1):
        yield


def _first_coordinate_data(rng, n, d=5):
    """y = sin(2 x1) + x1 / 2 + N(0, 0.2^2); x ~ N(0, I_d): the relevant subspace is e_1."""
    x = rng.standard_normal((n, d))
    y = np.sin(2.0 * x[:, :1]) + 0.5 * x[:, :1] + 0.2 * rng.standard_normal((n, 1))
    return x, y


E1 = np.eye(5)[:1]


# ------------------------------------------------------------------ criterion and gradient
@pytest.mark.parametrize("kind", ["sce", "smi"])
@pytest.mark.parametrize("d_z", [1, 2])
def test_gradient_matches_central_differences(kind, d_z):
    rng = np.random.default_rng(0)
    x, y = _first_coordinate_data(rng, 60, d=4)
    y2 = np.hstack([y, rng.standard_normal((60, 1))])  # d_y = 2 exercises the E factor
    crit = SubspaceCriterion(x, y2, np.arange(0, 60, 3), sigma=0.7, lam=0.05, kind=kind)
    W = rng.standard_normal((d_z, 4))  # any W, not only orthonormal ones
    value, grad = crit.value_and_grad(W)
    assert value == pytest.approx(crit.value(W))
    h = 1e-6
    fd = np.zeros_like(W)
    for i, j in np.ndindex(*W.shape):
        e = np.zeros_like(W)
        e[i, j] = h
        fd[i, j] = (crit.value(W + e) - crit.value(W - e)) / (2 * h)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8 * np.abs(fd).max())


def test_criterion_is_rotation_invariant_within_the_subspace():
    """S depends on the row space only: the kernels see ||W (x - x_b)||."""
    rng = np.random.default_rng(1)
    x, y = _first_coordinate_data(rng, 50)
    crit = SubspaceCriterion(x, y, np.arange(25), sigma=0.8, lam=0.1)
    W = random_projection(2, 5, rng)
    q, _ = np.linalg.qr(rng.standard_normal((2, 2)))
    assert crit.value(q @ W) == pytest.approx(crit.value(W), rel=1e-10)


def test_sce_criterion_is_minus_twice_the_sample_sce():
    """With lam = 0, S = alpha^T v = mean p-tilde(y_m|z_m) (book §11.2.1): check it directly."""
    rng = np.random.default_rng(2)
    x, y = _first_coordinate_data(rng, 40)
    idx = np.arange(40)
    crit = SubspaceCriterion(x, y, idx, sigma=0.9, lam=1e-3)
    W = E1
    alpha = crit.alpha(W)
    z = x @ W.T
    phi = np.exp(-((z - z.T) ** 2 + (y - y.T) ** 2) / (2 * 0.9**2))  # phi_b(z_m, y_m)
    assert crit.value(W) == pytest.approx(np.mean(phi @ alpha), rel=1e-10)


@pytest.mark.parametrize("sigma", [0.02, 0.3, 1.0])  # 0.02: the log-space fallbacks
def test_heldout_losses_match_the_mixture_form(sigma):
    """The vectorised CV losses equal the log-space mixture formulas of density.lscde."""
    rng = np.random.default_rng(14)
    Z, Y = rng.standard_normal((30, 2)), rng.standard_normal((30, 2))
    Zc, Yc = Z[:10], Y[:10]
    log_kx = -sq_dist(Z, Zc) / (2 * sigma**2)
    ly = np.exp(-sq_dist(Y, Yc) / (2 * sigma**2))
    A = np.maximum(0.0, rng.standard_normal((10, 3)))
    sq, nll = (
        heldout_lscde(log_kx, ly, A, Yc, Y, sigma),
        heldout_lscde_nll(log_kx, ly, A, Yc, Y, sigma),
    )
    for j in range(3):
        act = A[:, j] > 0
        log_w = log_mixture_weights(log_kx[:, act], np.log(A[act, j]))
        assert sq[j] == pytest.approx(mixture_criterion(log_w, Yc[act], Y, sigma), rel=1e-10)
        ll = log_mixture_density(log_w, Yc[act], Y, sigma)
        assert nll[j] == pytest.approx(-ll.mean(), rel=1e-10)


# ------------------------------------------------------------------------- the manifold
def test_natural_gradient_is_tangent_and_geodesic_stays_orthonormal():
    rng = np.random.default_rng(3)
    W = random_projection(2, 6, rng)
    G = rng.standard_normal((2, 6))
    N = natural_gradient(W, G)
    np.testing.assert_allclose(N @ W.T, 0.0, atol=1e-12)
    W_perp = complement(W)
    np.testing.assert_allclose(
        np.vstack([W, W_perp]) @ np.vstack([W, W_perp]).T, np.eye(6), atol=1e-12
    )
    H = G @ W_perp.T
    for t in (0.01, 0.3, 1.5, 4.0):
        Wt = geodesic(W, W_perp, H, t)
        np.testing.assert_allclose(Wt @ Wt.T, np.eye(2), atol=1e-12)
    # Uphill: dW_t/dt at 0 is the natural gradient (the sign the book's text intends).
    h = 1e-6
    deriv = (geodesic(W, W_perp, H, h) - geodesic(W, W_perp, H, -h)) / (2 * h)
    np.testing.assert_allclose(deriv, N, atol=1e-7)


def test_line_search_increases_the_criterion_and_keeps_orthonormal_rows():
    rng = np.random.default_rng(4)
    x, y = _first_coordinate_data(rng, 80)
    crit = SubspaceCriterion(x, y, np.arange(0, 80, 2), sigma=0.5, lam=0.1)
    W = random_projection(1, 5, rng)
    for _ in range(5):
        s0, g = crit.value_and_grad(W)
        W_new, s1, t = geodesic_line_search(crit.value, W, g, s0, 0.25)
        assert s1 >= s0 and t >= 0
        np.testing.assert_allclose(W_new @ W_new.T, np.eye(1), atol=1e-12)
        W = W_new


def test_subspace_error_is_basis_free():
    rng = np.random.default_rng(5)
    W = random_projection(2, 5, rng)
    assert subspace_error(3.0 * W[::-1], W) == pytest.approx(0.0, abs=1e-12)
    assert subspace_error(np.eye(5)[:1], np.eye(5)[1:2]) == pytest.approx(np.sqrt(2.0))


# ----------------------------------------------------------------------------- reducers
@pytest.mark.parametrize("cv_loss", ["kl", "squared"])
@pytest.mark.parametrize("cls", REDUCERS)
def test_recovers_a_one_dimensional_subspace(cls, cv_loss):
    rng = np.random.default_rng(6)
    x, y = _first_coordinate_data(rng, 150)
    red = cls(n_components=1, random_state=0, cv_loss=cv_loss, **FAST).fit(x, y)
    W = red.components_
    np.testing.assert_allclose(W @ W.T, np.eye(1), atol=1e-10)
    assert red.n_components_ == 1
    assert subspace_error(red.subspace_, E1) < 0.2
    assert np.isfinite(red.objective_)
    assert red.objective_ == min(red.restart_objectives_)
    assert red.transform(x).shape == (150, 1)


def test_sce_lscde_is_not_worse_than_plain_lscde_held_out():
    rng = np.random.default_rng(7)
    x, y = _first_coordinate_data(rng, 150)
    x_te, y_te = _first_coordinate_data(rng, 1000)
    lscde = LSCDE(n_centers=60, random_state=0)
    plain = ReducedDensity(None, lscde).fit(x, y)
    sce = ReducedDensity(SCEReducer(n_components=1, random_state=0, **FAST), lscde).fit(x, y)
    assert sce.cde_error(x_te, y_te) < plain.cde_error(x_te, y_te)
    assert np.mean(sce.log_density(x_te, y_te)) > np.mean(plain.log_density(x_te, y_te))
    assert sce.score(x_te, y_te) > plain.score(x_te, y_te)


def test_dimension_chosen_by_cross_validation():
    rng = np.random.default_rng(8)
    x, y = _first_coordinate_data(rng, 150)
    red = SCEReducer(candidate_components=[1, 5], random_state=0, **FAST).fit(x, y)
    assert set(red.cde_cv_path_) == {1, 5}
    assert red.n_components_ == 1
    assert red.cde_cv_path_[1] < red.cde_cv_path_[5]
    np.testing.assert_allclose(red.components_path_[5], np.eye(5))


@pytest.mark.parametrize("cls", REDUCERS)
def test_same_seed_same_result(cls):
    rng = np.random.default_rng(9)
    x, y = _first_coordinate_data(rng, 60)
    a = cls(n_components=2, random_state=3, **FAST).fit(x, y)
    b = cls(n_components=2, random_state=3, **FAST).fit(x, y)
    np.testing.assert_array_equal(a.components_, b.components_)
    assert a.objective_ == b.objective_


@pytest.mark.parametrize("cls", REDUCERS)
def test_bad_input_raises_clear_errors(cls):
    rng = np.random.default_rng(10)
    x, y = _first_coordinate_data(rng, 40)
    with pytest.raises(ValueError, match="n_components=6 is out of range"):
        cls(n_components=6).fit(x, y)
    with pytest.raises(ValueError, match="n_components"):
        cls(n_components=0).fit(x, y)
    bad = x.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        cls(n_components=1).fit(bad, y)
    with pytest.raises(ValueError, match="2-D"):
        cls(n_components=1).fit(x[:, 0], y)
    with pytest.raises(ValueError, match="rows"):
        cls(n_components=1).fit(x, y[:-1])
    with pytest.raises(ValueError, match="too few samples"):
        cls(n_components=1, n_folds=5).fit(x[:8], y[:8])
    with pytest.raises(ValueError, match="cv_loss"):
        cls(n_components=1, cv_loss="l1").fit(x, y)
    with pytest.raises(ValueError, match="lams"):
        cls(n_components=1, lams=[-1.0]).fit(x, y)
    with pytest.raises(RuntimeError, match="not fitted"):
        cls().transform(x)
    red = cls(n_components=1, random_state=0, **FAST).fit(x, y)
    with pytest.raises(ValueError, match=r"expected \(n, 5\)"):
        red.transform(x[:, :3])


# ------------------------------------------------------------------------- composition
def test_identity_projection_is_plain_lscde():
    rng = np.random.default_rng(11)
    x, y = _first_coordinate_data(rng, 60)
    est = LSCDE(n_centers=30, random_state=0)
    composed = ReducedDensity(FixedProjection(), est).fit(x, y)
    direct = LSCDE(n_centers=30, random_state=0).fit(x, y)
    np.testing.assert_allclose(composed.log_density(x, y), direct.log_density(x, y))
    assert composed.cde_error(x, y) == pytest.approx(direct.cde_error(x, y))
    assert composed.score(x, y) == pytest.approx(direct.score(x, y))
    assert not hasattr(est, "alpha_")  # the given estimator is copied, not fitted in place


def test_select_by_estimator_and_kde_after_smi():
    rng = np.random.default_rng(12)
    x, y = _first_coordinate_data(rng, 120)
    model = ReducedDensity(
        SMIReducer(candidate_components=[1, 5], random_state=0, **FAST),
        EpsNeighbourKDE(random_state=0),
        select="estimator",
    ).fit(x, y)
    assert set(model.selection_scores_) == {1, 5}
    assert model.n_components_ == min(model.selection_scores_, key=model.selection_scores_.get)
    draws = model.sample(x[:7], np.random.default_rng(0))
    assert draws.shape == (7, 1) and np.all(np.isfinite(draws))


def test_reduced_model_drives_model_env():
    """A 3-D state whose first coordinate alone moves: a reduced LSCDE as transition model."""
    rng = np.random.default_rng(13)
    s = rng.uniform(-1, 1, (150, 3))
    a = rng.uniform(-1, 1, (150, 1))
    s_next = np.hstack([s[:, :1] + 0.5 * a, s[:, 1:]]) + 0.05 * rng.standard_normal((150, 3))
    X = np.hstack([s, a])
    model = ReducedDensity(
        SCEReducer(n_components=3, random_state=0, **FAST), LSCDE(n_centers=60, random_state=0)
    ).fit(X, s_next)
    env = ModelEnv(model, lambda s, a, s_: -np.abs(s_[:, 0]), lambda n, g: g.uniform(-1, 1, (n, 3)))
    ep_a = env.rollout(UniformBoxPolicy(-1, 1), 20, 4, np.random.default_rng(0))
    ep_b = env.rollout(UniformBoxPolicy(-1, 1), 20, 4, np.random.default_rng(0))
    assert ep_a.states.shape == (20, 5, 3)
    np.testing.assert_array_equal(ep_a.states, ep_b.states)
    assert np.all(np.isfinite(model.log_density(X, s_next)))


# ------------------------------------------------------- eigensolver on badly scaled matrices
def _badly_scaled_gram(seed: int = 0) -> np.ndarray:
    """An SMI ``H-hat`` of the failing kind: narrow kernels on integer-valued (tied) data.

    The product of two kernel Grams at a width below the data's spacing (tied inputs give
    exact 1s, the rest underflows to exact zeros), times per-centre scales spanning 300
    orders of magnitude, plus subnormal entries where a pair of centres barely overlaps.
    """
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 6, size=(80, 2)).astype(float)
    y = rng.poisson(1.0, size=(80, 1)).astype(float)  # zero-inflated, tied
    c = np.arange(40)
    kx = np.exp(-sq_dist(x, x[c]) / (2 * 0.05**2))
    ly = np.exp(-sq_dist(y, y[c]) / (2 * 0.05**2))
    h = (kx.T @ kx / 80) * (ly.T @ ly / 80)
    scale = np.exp(-rng.uniform(0.0, 340.0, size=40))
    h = h * scale[:, None] * scale[None, :]
    far = np.triu(rng.random((40, 40)) < 0.1, 1) & (h == 0)
    h[far] = np.finfo(float).tiny * rng.uniform(1e-6, 0.5, size=far.sum())
    return np.triu(h) + np.triu(h, 1).T


def test_badly_scaled_gram_has_the_failing_structure():
    h = _badly_scaled_gram()
    tiny = np.finfo(float).tiny
    assert np.all(np.isfinite(h)) and np.array_equal(h, h.T)
    assert np.mean(h == 0) > 0.5
    assert np.sum((h != 0) & (np.abs(h) < tiny)) > 20


def test_symmetric_eigh_decomposes_a_badly_scaled_gram():
    from statrl_drake.density.solvers import symmetric_eigh

    h = _badly_scaled_gram()
    e, q = symmetric_eigh(h)
    assert np.all(np.diff(e) >= 0)
    np.testing.assert_allclose(q.T @ q, np.eye(len(e)), atol=1e-12)
    np.testing.assert_allclose(q @ np.diag(e) @ q.T, h, atol=1e-14 * max(1e-300, np.abs(h).max()))


def test_symmetric_eigh_falls_back_when_divide_and_conquer_fails(monkeypatch):
    """LAPACK's 'Eigenvalues did not converge' from evd: the next driver takes over, and
    ridge_path (SMI's lam path) still gives the direct solves."""
    import scipy.linalg

    from statrl_drake.density import solvers as lscde_module
    from statrl_drake.reduction.selection import ridge_path

    calls = []

    def failing_evd(a, *args, driver=None, **kwargs):
        calls.append(driver)
        if driver == "evd":
            raise np.linalg.LinAlgError("Eigenvalues did not converge")
        return scipy.linalg.eigh(a, *args, driver=driver, **kwargs)

    monkeypatch.setattr(lscde_module, "eigh", failing_evd)
    h = _badly_scaled_gram() + np.diag(np.linspace(0.0, 1.0, 40))  # a well-posed solve too
    v = np.random.default_rng(1).uniform(size=40)
    lams = [1e-3, 1e-2, 1e-1]
    path = ridge_path(h, v, lams)
    assert calls[:2] == ["evd", "evr"]
    for j, lam in enumerate(lams):
        np.testing.assert_allclose(path[:, j], np.linalg.solve(h + lam * np.eye(40), v), rtol=1e-8)


def test_symmetric_eigh_names_every_driver_when_all_fail(monkeypatch):
    from statrl_drake.density import solvers as lscde_module

    def always_fails(a, *args, driver=None, **kwargs):
        raise np.linalg.LinAlgError(f"{driver} did not converge")

    monkeypatch.setattr(lscde_module, "eigh", always_fails)
    with pytest.raises(np.linalg.LinAlgError, match="evd.*evr.*ev.*subnormals flushed"):
        lscde_module.symmetric_eigh(_badly_scaled_gram())


class _AutoCriterion:
    """A stand-in estimator whose ``cv_loss="auto"`` settles on the log-loss for 1-D ``z``
    only; its squared-loss scores are on another scale than its log-loss ones."""

    SCORES = {"kl": {1: 0.5, 5: 0.9}, "squared": {1: -0.4, 5: -0.3}}

    def __init__(self, cv_loss="auto"):
        self.cv_loss = cv_loss

    def fit(self, z, y):
        d = z.shape[1]
        self.cv_loss_ = self.cv_loss if self.cv_loss != "auto" else ("kl" if d == 1 else "squared")
        self.cv_scores_ = np.array([self.SCORES[self.cv_loss_][d]])
        return self

    def log_density(self, z, y):
        return np.zeros(len(z))

    def sample(self, z, rng):
        return np.zeros((len(z), 1))


def test_select_by_estimator_compares_one_criterion_across_z():
    rng = np.random.default_rng(12)
    x, y = _first_coordinate_data(rng, 120)
    reducer = SMIReducer(candidate_components=[1, 5], random_state=0, **FAST).fit(x, y)
    model = ReducedDensity(reducer, _AutoCriterion(), select="estimator", prefit=True).fit(x, y)
    # mixed, the squared loss of z = x (-0.3) would beat the log-loss of 1-D z (0.5)
    assert model.selection_scores_ == {1: 0.5, 5: 0.9}
    assert model.n_components_ == 1 and model.estimator_.cv_loss_ == "kl"
    fixed = ReducedDensity(reducer, _AutoCriterion("squared"), select="estimator", prefit=True)
    assert fixed.fit(x, y).selection_scores_ == {1: -0.4, 5: -0.3}
