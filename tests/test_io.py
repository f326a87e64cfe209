"""statrl_drake.io round trips: every savable class gives the same predictions after load."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from statrl_drake import io
from statrl_drake.data import Episodes
from statrl_drake.density import LSCDE, EpsNeighbourKDE, GaussianProcessModel
from statrl_drake.features import (
    ConstantFeature,
    FeatureConcat,
    GaussianKernel,
    LinearStateFeatures,
    StateActionCopy,
)
from statrl_drake.model_based import ModelBasedResult
from statrl_drake.policies import (
    DeterministicLinearPolicy,
    EpsilonGreedyPolicy,
    GaussianLinearPolicy,
    GaussianPrior,
    GibbsPolicy,
    GreedyPolicy,
    TabularPolicy,
    UniformPolicy,
)
from statrl_drake.reduction import FixedProjection, ReducedDensity, SCEReducer, SMIReducer
from statrl_drake.search.common import SearchResult


def _round_trip(obj, tmp_path, name="obj.npz"):
    path = tmp_path / name
    io.save(obj, path)
    loaded = io.load(path)
    assert type(loaded) is type(obj)
    return loaded


# ------------------------------------------------------------------- policies
def _kernels() -> FeatureConcat:
    centers = np.array([[0.0, 0.0], [1.0, -1.0], [-0.5, 2.0]])
    return FeatureConcat([GaussianKernel(centers, 0.7), ConstantFeature()])


def _states(m=20, d=2):
    return np.random.default_rng(5).normal(size=(m, d))


@pytest.mark.parametrize(
    "make",
    [
        lambda: GreedyPolicy(StateActionCopy(_kernels(), 3), np.linspace(-1, 1, 12)),
        lambda: EpsilonGreedyPolicy(
            StateActionCopy(_kernels(), 3), np.linspace(1, -1, 12), epsilon=0.3
        ),
        lambda: GibbsPolicy(StateActionCopy(_kernels(), 3), np.sin(np.arange(12)), tau=0.4),
    ],
    ids=["greedy", "epsilon_greedy", "gibbs"],
)
def test_q_policies_act_and_score_the_same_after_load(tmp_path, make):
    policy = make()
    loaded = _round_trip(policy, tmp_path)
    s = _states()
    np.testing.assert_array_equal(loaded.params, policy.params)
    np.testing.assert_array_equal(loaded.probabilities(s), policy.probabilities(s))
    np.testing.assert_array_equal(
        loaded.sample(s, np.random.default_rng(1)), policy.sample(s, np.random.default_rng(1))
    )
    a = policy.sample(s, np.random.default_rng(2))
    np.testing.assert_array_equal(loaded.log_prob(s, a), policy.log_prob(s, a))
    assert repr(loaded.features) == repr(policy.features)
    for name in ("epsilon", "tau"):
        assert getattr(loaded, name, None) == getattr(policy, name, None)


def test_gibbs_gradient_is_the_same_after_load(tmp_path):
    policy = GibbsPolicy(StateActionCopy(_kernels(), 3), np.cos(np.arange(12)), tau=0.5)
    loaded = GibbsPolicy.load(_save(policy, tmp_path))
    s = _states()
    a = policy.sample(s, np.random.default_rng(0))
    np.testing.assert_array_equal(loaded.grad_log_prob(s, a), policy.grad_log_prob(s, a))


def _save(obj, tmp_path, name="obj.npz"):
    path = tmp_path / name
    obj.save(path)
    return path


@pytest.mark.parametrize(
    "make",
    [
        lambda: GaussianLinearPolicy(LinearStateFeatures(2), 2, np.arange(4.0).reshape(2, 2), 0.3),
        lambda: GaussianLinearPolicy(_kernels(), 1, np.arange(4.0), sigma=2.0),
        lambda: DeterministicLinearPolicy(
            FeatureConcat([LinearStateFeatures(2), ConstantFeature()]), 2, np.arange(6.0)
        ),
    ],
    ids=["gaussian_linear", "gaussian_kernels", "deterministic"],
)
def test_continuous_policies_act_and_score_the_same_after_load(tmp_path, make):
    policy = make()
    loaded = _round_trip(policy, tmp_path)
    s = _states()
    np.testing.assert_array_equal(loaded.params, policy.params)
    np.testing.assert_array_equal(
        loaded.sample(s, np.random.default_rng(3)), policy.sample(s, np.random.default_rng(3))
    )
    assert loaded.action_dim == policy.action_dim
    if policy.stochastic:
        a = policy.sample(s, np.random.default_rng(4))
        np.testing.assert_array_equal(loaded.log_prob(s, a), policy.log_prob(s, a))
        np.testing.assert_array_equal(loaded.grad_log_prob(s, a), policy.grad_log_prob(s, a))
    else:
        thetas = np.random.default_rng(6).normal(size=(s.shape[0], policy.n_params))
        np.testing.assert_array_equal(
            loaded.sample_with_params(s, thetas), policy.sample_with_params(s, thetas)
        )


def test_tabular_and_uniform_policies_round_trip(tmp_path):
    table = TabularPolicy(np.array([[0.2, 0.8], [1.0, 0.0], [0.5, 0.5]]), offset=1)
    loaded = _round_trip(table, tmp_path, "table.npz")
    labels = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(loaded.probabilities(labels), table.probabilities(labels))
    assert loaded.offset == 1
    uniform = _round_trip(UniformPolicy(4), tmp_path, "uniform.npz")
    assert uniform.n_actions == 4


def test_prior_draws_the_same_parameters_after_load(tmp_path):
    prior = GaussianPrior([0.5, -1.0, 2.0], tau=[0.1, 1.0, 3.0])
    loaded = GaussianPrior.load(_save(prior, tmp_path))
    np.testing.assert_array_equal(
        loaded.sample(7, np.random.default_rng(8)), prior.sample(7, np.random.default_rng(8))
    )
    thetas = prior.sample(5, np.random.default_rng(9))
    np.testing.assert_array_equal(loaded.log_prob(thetas), prior.log_prob(thetas))
    np.testing.assert_array_equal(loaded.params, prior.params)


def test_a_feature_alone_round_trips(tmp_path):
    features = StateActionCopy(_kernels(), 2)
    loaded = StateActionCopy.load(_save(features, tmp_path))
    s, a = _states(), np.arange(20) % 2
    np.testing.assert_array_equal(loaded(s, a), features(s, a))


# --------------------------------------------------------------------- models
def _xy(n=120, dx=3, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, dx))
    Y = np.column_stack([np.sin(X[:, 0]), X[:, 0] * 0.5]) + 0.1 * rng.normal(size=(n, 2))
    return X, Y


def _check_density(loaded, model, X, Y):
    np.testing.assert_array_equal(loaded.log_density(X, Y), model.log_density(X, Y))
    np.testing.assert_array_equal(
        loaded.sample(X, np.random.default_rng(11)), model.sample(X, np.random.default_rng(11))
    )
    assert loaded.score(X, Y) == model.score(X, Y)


@pytest.mark.parametrize(
    "make",
    [
        lambda: LSCDE(n_centers=40, sigmas=[0.3, 1.0], lams=[0.01, 0.1], random_state=0),
        lambda: LSCDE(n_centers=30, widths="separate", sigma=1.0, sigma_y=0.3, lam=0.1),
        lambda: EpsNeighbourKDE(random_state=1),
        lambda: GaussianProcessModel(max_iter=10, random_state=2),
    ],
    ids=["lscde", "lscde_separate", "eps_kde", "gp"],
)
def test_fitted_models_predict_and_sample_the_same_after_load(tmp_path, make):
    X, Y = _xy()
    model = make().fit(X, Y)
    loaded = _round_trip(model, tmp_path)
    Xq, Yq = _xy(30, seed=1)
    _check_density(loaded, model, Xq, Yq)


def test_an_unfitted_model_keeps_its_hyper_parameters_and_generator(tmp_path):
    model = LSCDE(n_centers=25, sigmas=np.array([0.5, 1.0]), random_state=np.random.default_rng(4))
    loaded = _round_trip(model, tmp_path)
    assert not hasattr(loaded, "alpha_")
    X, Y = _xy()
    _check_density(loaded.fit(X, Y), model.fit(X, Y), X[:10], Y[:10])


@pytest.mark.parametrize("reducer_class", [SCEReducer, SMIReducer])
def test_reducers_and_reduced_models_round_trip(tmp_path, reducer_class):
    X, Y = _xy(80)
    reducer = reducer_class(
        n_components=None, candidate_components=[1, 3], n_restarts=1, max_iter=3,
        n_centers=20, n_folds=2, random_state=0,
    )  # fmt: skip
    model = ReducedDensity(reducer, LSCDE(n_centers=20, random_state=1)).fit(X, Y)
    loaded = _round_trip(model, tmp_path)
    np.testing.assert_array_equal(loaded.transform(X), model.transform(X))
    _check_density(loaded, model, X[:20], Y[:20])
    fitted = _round_trip(model.reducer_, tmp_path, "reducer.npz")
    np.testing.assert_array_equal(fitted.transform(X), model.reducer_.transform(X))
    assert fitted.components_path_.keys() == model.reducer_.components_path_.keys()
    assert fitted.objective_ == model.reducer_.objective_


def test_fixed_projections_and_unreduced_models_round_trip(tmp_path):
    X, Y = _xy(60)
    for reducer in (FixedProjection([[1.0, 1.0, 0.0]]), None):
        model = ReducedDensity(reducer, EpsNeighbourKDE(eps=0.5, h=0.3)).fit(X, Y)
        loaded = _round_trip(model, tmp_path)
        _check_density(loaded, model, X[:15], Y[:15])


# -------------------------------------------------------------------- results
def _search_result(k=4, p=6, tests=True) -> SearchResult:
    rng = np.random.default_rng(12)
    return SearchResult(
        params=np.abs(rng.normal(size=(k + 1, p))) + 0.1,
        returns=rng.normal(size=k),
        gradient_norms=np.abs(rng.normal(size=k)),
        max_log_weights=np.zeros(k),
        baselines=rng.normal(size=k),
        effective_sample_sizes=np.full(k, 10.0),
        n_samples=np.full(k, 10),
        resets=np.arange(k),
        test_returns=rng.normal(size=k + 1) if tests else None,
    )


@pytest.mark.parametrize("tests", [True, False])
def test_search_results_round_trip(tmp_path, tests):
    result = _search_result(tests=tests)
    loaded = SearchResult.load(_save(result, tmp_path))
    assert loaded.to_dict() == result.to_dict()
    assert loaded.n_samples.dtype.kind == "i"


def test_model_based_results_round_trip_with_their_model_and_episodes(tmp_path):
    rng = np.random.default_rng(13)
    episodes = Episodes(rng.normal(size=(5, 4, 2)), rng.normal(size=(5, 3, 1)), np.ones((5, 3)))
    X, Y = _xy(60)
    model = LSCDE(n_centers=20, random_state=0).fit(X, Y)
    result = ModelBasedResult(_search_result(3, 6), episodes, model, np.array([0, 3]))
    loaded = ModelBasedResult.load(_save(result, tmp_path))
    assert loaded.search.to_dict() == result.search.to_dict()
    np.testing.assert_array_equal(loaded.real_episodes.states, episodes.states)
    np.testing.assert_array_equal(loaded.test_iterations, [0, 3])
    _check_density(loaded.model, model, X[:10], Y[:10])
    np.testing.assert_array_equal(loaded.final_prior.params, result.final_prior.params)


def test_episodes_go_through_their_own_archive(tmp_path):
    episodes = Episodes(np.zeros((2, 3, 1)), np.zeros((2, 2, 1), int), np.ones((2, 2)), n_actions=2)
    path = tmp_path / "episodes.npz"
    io.save(episodes, path)
    np.testing.assert_array_equal(Episodes.load(path).rewards, episodes.rewards)
    assert io.load(path).n_actions == 2


# ------------------------------------------- files saved by an earlier version
SAVED_030 = pathlib.Path(__file__).parent / "data" / "saved_0.3.0"


@pytest.mark.parametrize(
    "name", ["lscde", "lscde_per_input", "lscde_fixed", "kde", "gp", "ensemble"]
)
def test_files_saved_by_version_0_3_0_load_and_predict_the_same(name, tmp_path):
    """Files written by statrl_drake 0.3.0 (its hand-written states, ``cv_scores_``) load
    into the declared-attribute state and give the predictions stored beside them
    (``data/saved_0.3.0/make_files.py`` wrote both)."""
    expected = json.loads((SAVED_030 / "expected.json").read_text())
    X, Y = np.array(expected["X"]), np.array(expected["Y"])
    model = io.load(SAVED_030 / f"{name}.npz")
    np.testing.assert_array_equal(model.log_density(X, Y), expected[name]["log_density"])
    np.testing.assert_array_equal(
        model.sample(X, np.random.default_rng(1)), expected[name]["sample"]
    )
    if "cv_scores_" in expected[name]:
        old = expected[name]["cv_scores_"]
        assert (model.cv_losses_ is None) == (old is None)
        if old is not None:
            np.testing.assert_array_equal(model.cv_losses_, old)
            with pytest.warns(DeprecationWarning, match="cv_losses_"):
                np.testing.assert_array_equal(model.cv_scores_, old)
    # and it saves again under the new names, loading to the same model
    io.save(model, tmp_path / "again.npz")
    again = io.load(tmp_path / "again.npz")
    np.testing.assert_array_equal(again.log_density(X, Y), expected[name]["log_density"])


def test_unfitted_file_of_version_0_3_0_loads_unfitted():
    model = io.load(SAVED_030 / "lscde_unfitted.npz")
    assert type(model).__name__ == "LSCDE" and model.n_centers == 20
    assert not hasattr(model, "alpha_")


def test_declared_state_refuses_a_wrong_shape():
    """The declaration binds the named dimensions: ``alpha_`` must have one entry per
    centre, ``x_scale_`` one positive entry per input."""
    rng = np.random.default_rng(0)
    X = rng.standard_normal((40, 2))
    model = LSCDE(n_centers=10, sigma=1.0, lam=0.1, random_state=0).fit(X, X[:, :1])
    state = model._state()
    bad = {**state, "fitted": {**state["fitted"], "alpha_": state["fitted"]["alpha_"][:-1]}}
    with pytest.raises(ValueError, match=r"alpha_ has shape \(9,\), expected \(10,\)"):
        LSCDE._from_state(bad)
    bad = {**state, "fitted": {**state["fitted"], "x_scale_": -state["fitted"]["x_scale_"]}}
    with pytest.raises(ValueError, match="x_scale_ must be positive"):
        LSCDE._from_state(bad)
    incomplete = {**state, "fitted": {k: v for k, v in state["fitted"].items() if k != "lam_"}}
    with pytest.raises(ValueError, match="lam_ is missing"):
        LSCDE._from_state(incomplete)
