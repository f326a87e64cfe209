"""eps-KDE's width selection on outputs with ties (integer-valued, zero-inflated)."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from statrl_drake.density import EpsNeighbourKDE
from statrl_drake.density.kde import tie_resolution


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(1):
        yield


def test_tie_resolution():
    assert tie_resolution(np.array([[0.5], [1.7], [2.9]])) == 0.0  # no ties
    assert tie_resolution(np.array([[0.0], [2.0], [2.0], [4.0], [7.0]])) == 2.0
    zero_inflated = np.array([[0.0], [0.0], [0.0], [0.3], [0.31], [5.0]])
    assert tie_resolution(zero_inflated) == pytest.approx(0.3)  # the atom's nearest value
    two = np.column_stack([[0.0, 0.0, 3.0, 9.0], [0.1, 0.2, 0.3, 0.4]])
    assert tie_resolution(two) == 3.0  # the largest over columns


def _counts(rep: int, n: int = 400):
    rng = np.random.default_rng([7, rep])
    x = rng.normal(size=(n, 3))
    return x, rng.poisson(np.exp(0.5 + 0.7 * x[:, 0]))[:, None].astype(float)


def _zero_inflated(rep: int, n: int = 400):
    rng = np.random.default_rng([7, rep])
    x = rng.normal(size=(n, 3))
    y = np.where(rng.random(n) < 0.5, 0.0, np.exp(1 + x[:, 0] + 0.5 * rng.normal(size=n)))
    return x, y[:, None]


def _fit_and_test(data, **options):
    x, y = data
    model = EpsNeighbourKDE(random_state=0, **options).fit(x[:150], y[:150])
    return model, model.cde_error(x[150:], y[150:]), model.log_density(x[150:], y[150:]).mean()


def test_squared_loss_cv_collapses_on_counts_and_the_floor_prevents_it():
    data = _counts(0)
    bare, err_bare, ll_bare = _fit_and_test(data, h_floor=None, cv_loss="squared")
    guarded, err_guarded, ll_guarded = _fit_and_test(data)
    assert bare.h_ == pytest.approx(10**-1.5)  # the smallest candidate
    assert ll_bare < -10.0  # "excellent" squared loss, hopeless likelihood
    assert err_bare < err_guarded
    assert guarded.h_floor_ == pytest.approx(0.5 / data[1][:150].std())  # half a count
    assert guarded.h_ >= guarded.h_floor_ and ll_guarded > -4.0


def test_zero_inflated_outputs_need_the_likelihood_criterion():
    """The atom at 0 sits next to small positive values: the floor (half that gap) is far
    below a useful width and least-squares CV still picks the narrowest candidate above
    it; the held-out log-likelihood as the criterion does not collapse, and the default
    ``"auto"`` switches to it."""
    for rep in range(3):
        data = _zero_inflated(rep)
        squared, _, ll_squared = _fit_and_test(data, cv_loss="squared")
        kl, _, ll_kl = _fit_and_test(data, cv_loss="kl")
        auto, _, ll_auto = _fit_and_test(data)
        kept = np.logspace(-1.5, 0, 7)
        assert squared.h_ == pytest.approx(kept[kept >= squared.h_floor_].min())
        assert ll_squared < -40.0 and ll_kl > -10.0 and kl.h_ > 5 * squared.h_
        assert auto.cv_loss_ == "kl" and auto.h_ == kl.h_ and ll_auto == ll_kl


def test_auto_is_the_squared_loss_on_continuous_outputs():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(200, 2))
    y = (np.sin(2 * x[:, 0]) + 0.3 * rng.normal(size=200))[:, None]
    auto = EpsNeighbourKDE(random_state=0).fit(x, y)
    squared = EpsNeighbourKDE(random_state=0, cv_loss="squared").fit(x, y)
    assert tie_resolution(y) == 0.0 and auto.cv_loss_ == "squared"
    assert (auto.eps_, auto.h_) == (squared.eps_, squared.h_)
    np.testing.assert_array_equal(auto.cv_losses_, squared.cv_losses_)


def test_explicit_h_is_not_bounded_and_bad_options_raise():
    x, y = _counts(1, 60)
    assert EpsNeighbourKDE(h=0.01, eps=1.0).fit(x, y).h_ == 0.01
    assert EpsNeighbourKDE(h_floor=5.0, hs=[0.1, 1.0], eps=1.0).fit(x, y).h_ == 5.0
    with pytest.raises(ValueError, match="cv_loss"):
        EpsNeighbourKDE(cv_loss="abs").fit(x, y)
    with pytest.raises(ValueError, match="h_floor"):
        EpsNeighbourKDE(h_floor="data").fit(x, y)
