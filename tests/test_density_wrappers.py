"""The meta-estimators FitOnSubsample and InUnits: what they fit, their units, clone, save."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from statrl_drake import density, io
from statrl_drake.density import LSCDE, FitOnSubsample, InUnits, clone, innermost


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(1):
        yield


def _data(n=200, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, (n, 2))
    return x, np.sin(2 * x[:, :1]) + 0.1 * rng.standard_normal((n, 1))


def test_fit_on_subsample_fits_the_seeded_rows():
    x, y = _data()
    model = FitOnSubsample(LSCDE(n_centers=30, random_state=4), n_samples=80, random_state=9)
    model.fit(x, y)
    keep = np.sort(np.random.default_rng(9).choice(200, 80, False))
    direct = LSCDE(n_centers=30, random_state=4).fit(x[keep], y[keep])
    np.testing.assert_array_equal(model.log_density(x, y), direct.log_density(x, y))
    np.testing.assert_array_equal(
        model.sample(x, np.random.default_rng(2)), direct.sample(x, np.random.default_rng(2))
    )
    assert model.cde_error(x, y) == direct.cde_error(x, y)
    # the given estimator is a hyper-parameter: fit leaves it unfitted
    assert not hasattr(model.estimator, "alpha_") and innermost(model) is model.estimator_
    # fewer rows than n_samples: all of them, no subsample drawn
    small = FitOnSubsample(LSCDE(n_centers=30, random_state=4), n_samples=500).fit(x, y)
    all_rows = LSCDE(n_centers=30, random_state=4).fit(x, y)
    np.testing.assert_array_equal(small.log_density(x, y), all_rows.log_density(x, y))


def test_in_units_is_the_model_of_the_scaled_data_with_its_jacobian():
    x, y = _data()
    f = 180.0 / np.pi
    model = InUnits(LSCDE(n_centers=30, standardize=False, random_state=1), f).fit(x, y)
    scaled = LSCDE(n_centers=30, standardize=False, random_state=1).fit(f * x, f * y)
    np.testing.assert_array_equal(
        model.log_density(x, y), scaled.log_density(f * x, f * y) + np.log(f)
    )
    np.testing.assert_array_equal(
        model.sample(x, np.random.default_rng(3)), scaled.sample(f * x, np.random.default_rng(3)) / f
    )
    assert model.cde_error(x, y) == pytest.approx(scaled.cde_error(f * x, f * y) * f, rel=1e-12)
    # a standardising estimator does not see the factor: the same density in the data's units
    plain = LSCDE(n_centers=30, random_state=1).fit(x, y)
    wrapped = InUnits(LSCDE(n_centers=30, random_state=1), f).fit(x, y)
    np.testing.assert_allclose(wrapped.log_density(x, y), plain.log_density(x, y), rtol=1e-9)
    with pytest.raises(ValueError, match="factor must be a finite number > 0"):
        InUnits(LSCDE(), factor=0.0).fit(x, y)


def test_clone_handles_nested_wrappers_and_nested_params():
    inner = LSCDE(n_centers=30, random_state=np.random.default_rng(5))
    model = FitOnSubsample(InUnits(inner, 2.0), n_samples=120, random_state=3)
    params = model.get_params(deep=True)
    assert params["estimator__factor"] == 2.0 and params["estimator__estimator__n_centers"] == 30
    twin = clone(model)
    assert type(twin.estimator) is InUnits and twin.estimator.estimator is not inner
    x, y = _data()
    model.fit(x, y)
    assert not hasattr(twin, "estimator_")
    twin.fit(x, y)  # the clone's generator was copied before model's fit drew from it
    np.testing.assert_array_equal(twin.log_density(x, y), model.log_density(x, y))
    assert type(innermost(model)) is LSCDE
    model.set_params(estimator__estimator__n_centers=12)
    assert model.estimator.estimator.n_centers == 12
    with pytest.raises(RuntimeError, match="not fitted"):
        clone(model).sample(x)


def test_wrappers_save_and_load_with_the_same_predictions(tmp_path):
    x, y = _data()
    model = FitOnSubsample(InUnits(LSCDE(n_centers=30, random_state=0), 3.0), 150, 1).fit(x, y)
    io.save(model, tmp_path / "m.npz")
    back = io.load(tmp_path / "m.npz")
    assert type(back) is FitOnSubsample and type(back.estimator_) is InUnits
    np.testing.assert_array_equal(back.log_density(x, y), model.log_density(x, y))
    np.testing.assert_array_equal(
        back.sample(x, np.random.default_rng(0)), model.sample(x, np.random.default_rng(0))
    )
    unfitted = FitOnSubsample(LSCDE(n_centers=5), 10)
    io.save(unfitted, tmp_path / "u.npz")
    assert not hasattr(io.load(tmp_path / "u.npz"), "estimator_")


def test_registered_as_meta_estimators():
    assert density.registered()["fit_on_subsample"] is FitOnSubsample
    assert type(density.make_estimator("in_units", estimator=LSCDE())) is InUnits
