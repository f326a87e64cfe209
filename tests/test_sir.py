"""Sliced inverse regression (Li 1991), the outside baseline of Tables 11.1 / 11.2."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from statrl_drake.density import LSCDE
from statrl_drake.reduction import ReducedDensity, subspace_error
from statrl_drake.reduction.sir import SIRReducer


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(1):
        yield


def _correlated_inputs(n: int, d: int, rng) -> np.ndarray:
    """Gaussian inputs with correlated, differently scaled coordinates (SIR must whiten)."""
    a = rng.normal(size=(d, d)) + 2 * np.eye(d)
    return rng.normal(size=(n, d)) @ a.T * np.linspace(0.5, 20.0, d)


def test_recovers_a_one_dimensional_central_subspace_with_correlated_inputs():
    rng = np.random.default_rng(0)
    x = _correlated_inputs(600, 6, rng)
    beta = np.array([1.0, -2.0, 0.0, 0.5, 0.0, 0.0]) / np.linspace(0.5, 20.0, 6)
    t = x @ beta / np.std(x @ beta)
    y = (t + 0.3 * t**3 + 0.2 * rng.normal(size=600))[:, None]
    sir = SIRReducer(n_components=1).fit(x, y)
    assert subspace_error(sir.subspace_, beta[None, :]) < 0.1
    np.testing.assert_allclose(sir.components_ @ sir.components_.T, np.eye(1), atol=1e-12)


def test_recovers_li_1991s_two_dimensional_example():
    """Li (1991), eq. 6.3: y = x1 / (0.5 + (x2 + 1.5)^2) + 0.5 e, x ~ N(0, I_5).

    The second direction is weak (eigenvalue ~0.14): at n = 1,000 the error was 0.11-0.30
    over 4 seeds, at 20,000 0.03-0.05, shrinking like 1/sqrt(n) as a consistent estimate
    should; the test checks the large-n value.
    """
    rng = np.random.default_rng(1)
    x = rng.normal(size=(20_000, 5))
    y = (x[:, 0] / (0.5 + (x[:, 1] + 1.5) ** 2) + 0.5 * rng.normal(size=20_000))[:, None]
    sir = SIRReducer(n_components=2, n_slices=10).fit(x, y)
    assert subspace_error(sir.subspace_, np.eye(5)[:2]) < 0.1
    assert sir.eigenvalues_[1] > 3 * sir.eigenvalues_[2]  # two directions stand out


def test_multi_output_by_kmeans_slices_and_tied_outputs():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(800, 5))
    y = np.column_stack([x[:, 0] + 0.2 * rng.normal(size=800), np.tanh(x[:, 1])])
    sir = SIRReducer(n_components=2, n_slices=12, random_state=0).fit(x, y)
    assert subspace_error(sir.subspace_, np.eye(5)[:2]) < 0.25
    # a Poisson count (ties, many zeros): slices never split a tie
    counts = rng.poisson(np.exp(0.8 * x[:, 2]))[:, None].astype(float)
    sir = SIRReducer(n_components=1).fit(x, counts)
    for value in np.unique(counts):
        assert np.unique(sir.slices_[counts[:, 0] == value]).size == 1
    assert subspace_error(sir.subspace_, np.eye(5)[2:3]) < 0.3


def test_sir_then_lscde_chooses_its_dimension_by_cross_validation():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(200, 4))
    y = (x[:, 0] + 0.2 * rng.normal(size=200))[:, None]
    model = ReducedDensity(
        SIRReducer(),
        LSCDE(n_centers=50, n_folds=3, random_state=0),
        select="estimator",
    ).fit(x, y)
    assert set(model.selection_scores_) == {1, 2, 3, 4}
    assert model.n_components_ == 1
    assert np.isfinite(model.score(x[:50], y[:50]))


def test_bad_arguments():
    x, y = np.zeros((20, 3)) + np.arange(20)[:, None], np.arange(20.0)[:, None]
    with pytest.raises(ValueError, match="n_slices"):
        SIRReducer(n_slices=11).fit(x, y)
    with pytest.raises(ValueError, match="n_components"):
        SIRReducer(n_components=4).fit(x, y)
    with pytest.raises(RuntimeError, match="not fitted"):
        SIRReducer().transform(x)
