"""LSCDE with a Gaussian width per input and output coordinate (``widths="per_input"``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import logsumexp

from statrl_drake import io
from statrl_drake.density import LSCDE


def _data(n=120, seed=0, scale=(1.0, 1.0, 1.0)):
    """y depends on x0 (sharply) and x1 (weakly); x2 is irrelevant noise."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 3))
    y = np.column_stack(
        [np.sin(2.0 * x[:, 0]) + 0.3 * x[:, 1] + 0.2 * rng.normal(size=n), x[:, 0] ** 2]
    )
    y[:, 1] += 0.3 * rng.normal(size=n)
    return x * np.asarray(scale), y


def _closed_form(x, y, wx, wy, lam, qx, qy):
    """Book §10.1.3 with the product kernel ``exp(-sum_j (x_j - u_j)^2 / (2 w_j^2))`` in
    standardised units, every sample a centre: alpha, then log p-hat(qy | qx) in raw units."""
    mx, sx, my, sy = x.mean(0), x.std(0), y.mean(0), y.std(0)
    xs, ys = (x - mx) / sx, (y - my) / sy
    kx = np.exp(-0.5 * (((xs[:, None, :] - xs[None, :, :]) / wx) ** 2).sum(-1))  # (m, b)
    ky = np.exp(-0.5 * (((ys[:, None, :] - ys[None, :, :]) / wy) ** 2).sum(-1))
    vv = np.exp(-0.25 * (((ys[:, None, :] - ys[None, :, :]) / wy) ** 2).sum(-1))
    u = np.prod(np.sqrt(np.pi) * wy) * vv * (kx.T @ kx) / len(x)
    h = (kx * ky).mean(0)
    alpha = np.maximum(0.0, np.linalg.solve(u + lam * np.eye(len(h)), h))
    qxs, qys = (qx - mx) / sx, (qy - my) / sy
    lkx = -0.5 * (((qxs[:, None, :] - xs[None, :, :]) / wx) ** 2).sum(-1)
    lky = -0.5 * (((qys[:, None, :] - ys[None, :, :]) / wy) ** 2).sum(-1)
    act = alpha > 0
    la = np.log(alpha[act])
    num = logsumexp(lkx[:, act] + lky[:, act] + la, axis=1)
    den = logsumexp(lkx[:, act] + la, axis=1) + np.sum(np.log(np.sqrt(2 * np.pi) * wy))
    return alpha, num - den - np.sum(np.log(sy))


def test_equal_widths_are_the_shared_width_model():
    x, y = _data()
    rng = np.random.default_rng(3)
    qx, qy = rng.normal(size=(25, 3)), rng.normal(size=(25, 2))
    shared = LSCDE(n_centers=40, sigma=0.6, lam=0.05, random_state=1).fit(x, y)
    per = LSCDE(
        n_centers=40, widths="per_input", input_widths=[0.6] * 3, output_widths=[0.6] * 2,
        lam=0.05, random_state=1,
    ).fit(x, y)  # fmt: skip
    np.testing.assert_array_equal(per.alpha_, shared.alpha_)
    np.testing.assert_array_equal(per.log_density(qx, qy), shared.log_density(qx, qy))
    assert per.cde_error(qx, qy) == shared.cde_error(qx, qy)
    np.testing.assert_array_equal(per.sample(qx, rng=5), shared.sample(qx, rng=5))
    np.testing.assert_array_equal(per.input_widths_, [0.6] * 3)
    np.testing.assert_array_equal(shared.output_widths_, [0.6] * 2)


def test_per_input_widths_match_the_closed_form():
    x, y = _data(n=60, seed=2)
    wx, wy, lam = np.array([0.3, 1.4, 6.0]), np.array([0.25, 0.7]), 0.02
    model = LSCDE(
        n_centers=None, widths="per_input", input_widths=wx, output_widths=wy, lam=lam
    ).fit(x, y)
    rng = np.random.default_rng(4)
    qx, qy = rng.normal(size=(30, 3)), rng.normal(size=(30, 2))
    alpha, log_p = _closed_form(x, y, wx, wy, lam, qx, qy)
    np.testing.assert_allclose(model.alpha_ / np.prod(wy / np.exp(np.mean(np.log(np.r_[wx, wy])))),
                               alpha, rtol=1e-7, atol=1e-10)  # fmt: skip
    np.testing.assert_allclose(model.log_density(qx, qy), log_p, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(model.input_widths_, wx, rtol=1e-12)
    np.testing.assert_allclose(model.output_widths_, wy, rtol=1e-12)
    # Table 11.1's error by quadrature of the closed-form density over a grid in y
    g = np.linspace(-4.0, 4.0, 161)
    gy = np.stack(np.meshgrid(g * y[:, 0].std() + y[:, 0].mean(),
                              g * y[:, 1].std() + y[:, 1].mean(), indexing="ij"), -1).reshape(-1, 2)  # fmt: skip
    cell = np.prod((g[1] - g[0]) * y.std(0))
    sq = [np.sum(np.exp(2 * _closed_form(x, y, wx, wy, lam, np.tile(q, (len(gy), 1)), gy)[1]))
          * cell for q in qx[:4]]  # fmt: skip
    expected = 0.5 * np.mean(sq) - np.mean(np.exp(log_p[:4]))
    assert model.cde_error(qx[:4], qy[:4]) == pytest.approx(expected, rel=1e-6)


def test_rescaling_an_input_changes_nothing_but_its_width():
    x, y = _data(n=100, seed=5)
    c = np.array([1.0, 1e3, 1.0])
    rng = np.random.default_rng(6)
    qx, qy = rng.normal(size=(40, 3)), rng.normal(size=(40, 2))
    a = LSCDE(n_centers=50, widths="per_input", random_state=0, width_sweeps=2).fit(x, y)
    b = LSCDE(n_centers=50, widths="per_input", random_state=0, width_sweeps=2).fit(
        x * c + [0.0, 7e3, 0.0], y
    )
    np.testing.assert_allclose(
        b.log_density(qx * c + [0.0, 7e3, 0.0], qy), a.log_density(qx, qy), rtol=1e-8
    )
    np.testing.assert_allclose(b.input_widths_, a.input_widths_, rtol=1e-8)  # standardised
    # without standardisation: the width of a rescaled input rescales with it
    wx, wy = np.array([0.4, 0.9, 2.0]), np.array([0.3, 0.5])
    raw = LSCDE(n_centers=None, widths="per_input", input_widths=wx, output_widths=wy,
                lam=0.05, standardize=False).fit(x, y)  # fmt: skip
    big = LSCDE(n_centers=None, widths="per_input", input_widths=wx * c, output_widths=wy,
                lam=0.05, standardize=False).fit(x * c, y)  # fmt: skip
    np.testing.assert_allclose(big.log_density(qx * c, qy), raw.log_density(qx, qy), rtol=1e-9)


def test_search_ignores_a_planted_irrelevant_input_and_beats_the_shared_width():
    x, y = _data(n=150, seed=7)
    rng = np.random.default_rng(8)
    qx, qy = _data(n=1000, seed=9)
    shared = LSCDE(n_centers=None, random_state=0).fit(x, y)
    per = LSCDE(n_centers=None, widths="per_input", random_state=0).fit(x, y)
    w = per.input_widths_
    assert w[2] > 50 * shared.sigma_  # x2 ignored: kernel factor ~1 over the data
    assert w[2] > 20 * max(w[0], w[1])
    assert w[0] < w[1]  # the sharp input gets the narrower width
    rec = per.width_search_
    assert rec["final"] < rec["initial"] - 0.05 and rec["evaluations"] > 10
    assert per.score(qx, qy) > shared.score(qx, qy) + 0.1
    del rng


def test_per_input_round_trip_and_errors(tmp_path):
    x, y = _data(n=60)
    model = LSCDE(n_centers=30, widths="per_input", random_state=0, width_sweeps=1).fit(x, y)
    path = tmp_path / "m.npz"
    io.save(model, path)
    loaded = io.load(path)
    q = np.random.default_rng(1).normal(size=(10, 3))
    np.testing.assert_array_equal(loaded.log_density(q, y[:10]), model.log_density(q, y[:10]))
    np.testing.assert_array_equal(loaded.input_widths_, model.input_widths_)
    with pytest.raises(ValueError, match="per_input"):
        LSCDE(input_widths=[1.0] * 3, output_widths=[1.0] * 2).fit(x, y)
    with pytest.raises(ValueError, match="both"):
        LSCDE(widths="per_input", input_widths=[1.0] * 3).fit(x, y)
    with pytest.raises(ValueError, match="3 finite positive"):
        LSCDE(widths="per_input", input_widths=[1.0, 0.0, 1.0], output_widths=[1, 1]).fit(x, y)
    with pytest.raises(ValueError, match="widths must be one of"):
        LSCDE(widths="diagonal").fit(x, y)


def test_eps_kde_input_scales():
    """Scales of 1 are the book's eps-KDE exactly; scaled inputs are ``x_j / s_j``; with
    ``"lscde"`` the irrelevant input's scale is the largest and the fit improves."""
    from statrl_drake.density import EpsNeighbourKDE

    x, y = _data(n=150, seed=7)
    qx, qy = _data(n=500, seed=9)
    plain = EpsNeighbourKDE(random_state=0).fit(x, y)
    ones = EpsNeighbourKDE(random_state=0, input_scales=[1.0, 1.0, 1.0]).fit(x, y)
    np.testing.assert_array_equal(ones.log_density(qx, qy), plain.log_density(qx, qy))
    s = np.array([0.5, 2.0, 4.0])
    scaled = EpsNeighbourKDE(eps=0.8, h=0.3, input_scales=s).fit(x, y)
    g = s / np.exp(np.mean(np.log(s)))
    u, uq = (x - x.mean(0)) / x.std(0) / g, (qx - x.mean(0)) / x.std(0) / g
    inside = np.sqrt(((uq[:, None, :] - u[None, :, :]) ** 2).sum(-1)) <= 0.8
    dens = np.exp(-0.5 * (((qy[:, None, :] - y[None, :, :]) / (0.3 * y.std(0))) ** 2).sum(-1))
    dens /= np.prod(np.sqrt(2 * np.pi) * 0.3 * y.std(0))
    some = inside.any(axis=1)
    assert some.sum() > 400
    expected = np.log((dens * inside).sum(1)[some] / inside.sum(1)[some])
    np.testing.assert_allclose(scaled.log_density(qx, qy)[some], expected, rtol=1e-9)
    learnt = EpsNeighbourKDE(random_state=0, input_scales="lscde").fit(x, y)
    assert np.argmax(learnt.input_scales_) == 2
    assert learnt.score(qx, qy) > plain.score(qx, qy)
    with pytest.raises(ValueError, match="input_scales"):
        EpsNeighbourKDE(input_scales=[1.0, -1.0, 1.0]).fit(x, y)


def test_per_input_lscde_after_a_reducer():
    """The reducers' estimator can be per-input LSCDE: one width per component of z."""
    from statrl_drake.reduction import ReducedDensity, SIRReducer

    x, y = _data(n=80, seed=11)
    model = ReducedDensity(
        SIRReducer(n_components=2, random_state=0),
        LSCDE(n_centers=30, widths="per_input", random_state=0, width_sweeps=1),
    ).fit(x, y)
    assert model.estimator_.input_widths_.shape == (2,)
    assert np.all(np.isfinite(model.log_density(x[:5], y[:5])))
