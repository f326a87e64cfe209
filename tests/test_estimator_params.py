"""The scikit-learn parameter protocol of the estimators and reducers: get/set_params, clone."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from statrl_drake import density, reduction
from statrl_drake.density import clone
from statrl_drake.density.peers import StatsmodelsConditionalKDE

CLASSES = [
    density.LSCDE,
    density.EpsNeighbourKDE,
    density.GaussianProcessModel,
    StatsmodelsConditionalKDE,
    reduction.SCEReducer,
    reduction.SMIReducer,
    reduction.SIRReducer,
    reduction.FixedProjection,
]


def _data(n=80, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, 2))
    return x, x[:, :1] + 0.3 * rng.standard_normal((n, 1))


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_get_params_lists_every_init_argument(cls):
    est = cls()
    names = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    params = est.get_params()
    assert sorted(params) == sorted(names)
    assert all(params[k] is getattr(est, k) for k in names)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_set_params_round_trip_and_refuses_unknown_names(cls):
    est = cls()
    name = sorted(est.get_params())[0]
    assert est.set_params(**{name: "marker"}) is est
    assert est.get_params()[name] == "marker"
    with pytest.raises(ValueError, match="not_a_parameter"):
        est.set_params(not_a_parameter=1)


def test_clone_is_unfitted_equal_params_and_copies_the_generator():
    x, y = _data()
    est = density.LSCDE(n_centers=30, lams=[0.1, 1.0], random_state=np.random.default_rng(3))
    twin = clone(est)
    assert twin is not est and type(twin) is type(est)
    assert twin.random_state is not est.random_state
    assert set(twin.get_params()) == set(est.get_params())
    est.fit(x, y)
    assert not hasattr(twin, "alpha_")
    # the clone's generator is in the state the original's was in before fit
    np.testing.assert_array_equal(twin.fit(x, y).alpha_, est.alpha_)
    refit = clone(est)
    assert not hasattr(refit, "alpha_")


def test_nested_params_of_a_reduced_density():
    est = reduction.ReducedDensity(reduction.FixedProjection(), density.LSCDE(lam=0.1))
    params = est.get_params()
    assert params["estimator__lam"] == 0.1 and "reducer__components" in params
    est.set_params(estimator__lam=0.5, select="estimator")
    assert est.estimator.lam == 0.5 and est.select == "estimator"
    twin = clone(est)
    assert twin.estimator is not est.estimator and twin.estimator.lam == 0.5
    with pytest.raises(ValueError, match="nope"):
        est.set_params(estimator__nope=1)


def test_clone_refuses_objects_without_params_unless_told():
    class Model:
        def fit(self, X, Y):
            self.fitted_ = True
            return self

    model = Model().fit(None, None)
    with pytest.raises(TypeError, match="get_params"):
        clone(model)
    copy = clone(model, safe=False)
    assert copy is not model and copy.fitted_
    with pytest.raises(TypeError, match="class"):
        clone(density.LSCDE)


def test_clone_detects_an_init_that_changes_its_arguments():
    class Doubling(density.ParamsMixin):
        def __init__(self, width=1.5):
            self.width = 2 * width

    with pytest.raises(RuntimeError, match="width"):
        clone(Doubling(1.5))


def test_sklearn_clone_uses_the_protocol():
    est = density.EpsNeighbourKDE(random_state=4)
    own = est.__sklearn_clone__()
    assert own is not est and own.get_params() == est.get_params()
    base = pytest.importorskip("sklearn.base")
    twin = base.clone(est)
    assert type(twin) is type(est) and twin.get_params() == est.get_params()
