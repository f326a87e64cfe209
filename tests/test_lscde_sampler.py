"""LSCDE's truncated sampler against the exact one (``sampler="exact" | "truncated"``).

The reference is the float64 mixture weight of every active centre (``_log_weights``):
the exact component distribution. Truncation at ``sampler_tol`` keeps the centres with
``log w_l >= max log w + log(sampler_tol / B)``; the distribution it samples is the exact one
restricted to those and renormalised, and its total variation distance to the exact one is
the dropped mass.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy import stats

from statrl_drake import io
from statrl_drake.density import LSCDE

N_DRAWS = 20000


@pytest.fixture(scope="module")
def two_clusters():
    """1-D inputs in a small cluster at 0 and a large one at 3: between them a query sees
    a few heavy centres and a plateau of light ones, the case truncation cuts into."""
    rng = np.random.default_rng(0)
    x = np.r_[rng.normal(0.0, 0.1, 20), rng.normal(3.0, 0.1, 180)][:, None]
    y = x + 0.2 * rng.standard_normal(x.shape)
    est = LSCDE(n_centers=None, sigma=0.2, lam=1e-3, sampler="truncated").fit(x, y)
    return est


def _with(est, **params):
    """A copy of the fitted ``est`` with other sampler settings."""
    out = copy.deepcopy(est)
    for name, value in params.items():
        setattr(out, name, value)
    return out


def _exact_probabilities(est, X):
    return np.exp(est._log_weights(X))


def _kept(est, X, tol):
    """The centres the truncation rule keeps, by the float64 log-weights."""
    lw = est._log_weights(X)
    return lw >= lw.max(1, keepdims=True) + np.log(tol / est.active_.size), lw


def _counts(est, x0, tol, seed):
    est.sampler_tol = tol
    pick, bound = est.sample_components(np.repeat(x0, N_DRAWS, axis=0), seed)
    return np.bincount(pick, minlength=est.active_.size), bound


def _chi_square_p(counts, p):
    """Goodness of fit of ``counts`` to probabilities ``p`` (bins with an expected count
    under 5 merged into one)."""
    expected = counts.sum() * p
    big = expected >= 5
    obs = np.r_[counts[big], counts[~big].sum()]
    exp = np.r_[expected[big], expected[~big].sum()]
    if exp[-1] == 0:
        obs, exp = obs[:-1], exp[:-1]
    return stats.chisquare(obs, exp * obs.sum() / exp.sum()).pvalue


def _loose_query(est, tol):
    """The query on a grid between the clusters where truncation at ``tol`` drops the most
    mass, among those with no log-weight within 0.05 of the cut (so float32 rounding
    cannot move a centre across it)."""
    grid = np.linspace(-0.5, 2.0, 251)[:, None]
    kept, lw = _kept(est, grid, tol)
    dropped = np.where(kept, 0.0, np.exp(lw)).sum(1)
    cut = lw.max(1, keepdims=True) + np.log(tol / est.active_.size)
    clear = np.abs(lw - cut).min(1) > 0.05
    i = int(np.argmax(np.where(clear, dropped, 0.0)))
    return grid[i : i + 1], dropped[i]


def test_tight_tolerance_draws_the_exact_component_distribution(two_clusters):
    est = two_clusters
    x0, _ = _loose_query(est, 0.9)  # a query where a loose tolerance cuts deep
    p = _exact_probabilities(est, x0)[0]
    counts, bound = _counts(est, x0, 1e-9, seed=1)
    assert np.all(bound <= 1e-9)
    assert _chi_square_p(counts, p) > 1e-3
    tv = 0.5 * np.abs(counts / N_DRAWS - p).sum()
    exact = _with(est, sampler="exact")
    exact_pick, _ = exact.sample_components(np.repeat(x0, N_DRAWS, axis=0), 2)
    exact_counts = np.bincount(exact_pick, minlength=est.active_.size)
    # the empirical distance of the truncated draws is that of as many exact draws
    tv_exact = 0.5 * np.abs(exact_counts / N_DRAWS - p).sum()
    assert tv < 2.0 * tv_exact + 0.01


def test_loose_tolerance_is_detectably_different(two_clusters):
    est = two_clusters
    tol = 0.9
    x0, dropped = _loose_query(est, tol)
    assert dropped > 0.01  # the case the test is about: a sizeable mass is cut
    kept, _ = _kept(est, x0, tol)
    p = _exact_probabilities(est, x0)[0]
    counts, bound = _counts(est, x0, tol, seed=3)
    assert counts[~kept[0]].sum() == 0  # a dropped centre is never drawn
    assert dropped <= bound[0] <= tol
    # the draws follow the truncated distribution, and not the exact one
    q = np.where(kept[0], p, 0.0) / p[kept[0]].sum()
    assert _chi_square_p(counts, q) > 1e-3
    assert _chi_square_p(counts, p) < 1e-12


@pytest.mark.parametrize("tol", [1e-6, 1e-3, 0.1, 0.9])
def test_dropped_mass_is_within_the_bound(two_clusters, tol):
    est = two_clusters
    est.sampler_tol = tol
    grid = np.linspace(-1.0, 4.0, 301)[:, None]
    kept, lw = _kept(est, grid, tol)
    dropped = np.where(kept, 0.0, np.exp(lw)).sum(1)  # exact: the TV distance
    _, bound = est.sample_components(grid, 0)
    assert np.all(bound <= tol)
    # float32 log-weights can move a centre at the cut: a relative slack of 1e-4
    assert np.all(dropped <= bound * (1 + 1e-4) + 1e-300)
    assert np.any(dropped > 0)


def test_sample_uses_the_components_and_is_seeded(two_clusters):
    est = two_clusters
    est.sampler_tol = 1e-3
    X = np.linspace(-1.0, 4.0, 500)[:, None]
    a = est.sample(X, np.random.default_rng(5))
    np.testing.assert_array_equal(a, est.sample(X, np.random.default_rng(5)))
    assert not np.array_equal(a, est.sample(X, np.random.default_rng(6)))
    # sample = the component's output centre plus sigma_y times a normal, read after
    rng = np.random.default_rng(5)
    pick, _ = est.sample_components(X, rng)
    ys = est.active_centers_y_[pick] + est.sigma_y_ * rng.standard_normal((len(X), 1))
    np.testing.assert_array_equal(a, est.y_mean_ + est.y_scale_ * ys)


def test_exact_sampler_reports_no_dropped_mass_and_same_stream(two_clusters):
    est = two_clusters
    X = np.linspace(-1.0, 4.0, 500)[:, None]
    assert LSCDE().sampler == "exact"  # the default
    exact = _with(est, sampler="exact")
    pick, bound = exact.sample_components(X, 7)
    assert np.all(bound == 0)
    # with one seed both samplers invert the same uniforms: at a tight tolerance they
    # pick the same centres (but where rounding puts a uniform on a CDF step)
    est.sampler_tol = 1e-9
    assert np.mean(est.sample_components(X, 7)[0] == pick) > 0.99


def test_far_queries_are_drawn_in_float64(two_clusters):
    est = two_clusters
    est.sampler_tol = 1e-3
    X = np.array([[300.0], [-1e4]])
    pick, bound = est.sample_components(X, 0)
    np.testing.assert_array_equal(bound, 0.0)
    # far away the nearest centre (largest weight) is drawn with probability ~1
    np.testing.assert_array_equal(pick, est._log_weights(X).argmax(1))


def test_save_load_keeps_the_sampler(two_clusters, tmp_path):
    est = two_clusters
    est.sampler_tol = 1e-3
    io.save(est, tmp_path / "m.npz")
    back = io.load(tmp_path / "m.npz")
    assert (back.sampler, back.sampler_tol) == ("truncated", 1e-3)
    X = np.linspace(-1.0, 4.0, 200)[:, None]
    np.testing.assert_array_equal(back.sample(X, 4), est.sample(X, 4))
    # a state written before the option existed loads with the exact sampler
    state = est._state()
    old = {k: v for k, v in state["params"].items() if k not in ("sampler", "sampler_tol")}
    loaded = LSCDE._from_state({**state, "params": old})
    assert (loaded.sampler, loaded.sampler_tol) == ("exact", LSCDE().sampler_tol)


def test_bad_sampler_options():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(30, 1))
    with pytest.raises(ValueError, match="sampler must be"):
        LSCDE(n_centers=10, sigma=0.5, lam=0.1, sampler="tree").fit(x, x)
    for tol in (0.0, 1.0, -1e-3, float("nan"), "small"):
        with pytest.raises(ValueError, match="sampler_tol"):
            LSCDE(n_centers=10, sigma=0.5, lam=0.1, sampler_tol=tol).fit(x, x)
    est = LSCDE(n_centers=10, sigma=0.5, lam=0.1).fit(x, x)
    est.sampler = "kdtree"
    with pytest.raises(ValueError, match="sampler must be"):
        est.sample(x, 0)
