"""BootstrapEnsemble: shapes, seeds, the one-member case, save/load, trajectory sampling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import logsumexp
from threadpoolctl import threadpool_limits

from statrl_drake import density, io
from statrl_drake.density import LSCDE, BootstrapEnsemble, GaussianProcessModel, clone
from statrl_drake.envs.continuous_chain import ContinuousChainWalk
from statrl_drake.model_based import ModelEnv, UniformBoxPolicy


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(1):
        yield


def _data(n=150, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-2.0, 2.0, (n, 2))
    y = np.c_[x.sum(1), x[:, 0] - x[:, 1]] / 2 + 0.2 * rng.standard_normal((n, 2))
    return x, y


def _lscde(**kw):
    return LSCDE(n_centers=40, lams=[1e-2, 1e-1], sigmas=[0.3, 0.6], **kw)


@pytest.fixture(scope="module")
def fitted():
    x, y = _data()
    return BootstrapEnsemble(_lscde(), n_members=3, random_state=4).fit(x, y), x, y


def test_shapes(fitted):
    ens, x, y = fitted
    assert len(ens.members_) == 3 and ens.member_seeds_.shape == (3,)
    assert ens.sample(x[:7], rng=0).shape == (7, 2)
    assert ens.log_density(x[:7], y[:7]).shape == (7,)
    assert ens.member_log_density(x[:7], y[:7]).shape == (3, 7)
    assert np.isfinite(ens.score(x, y))


def test_log_density_is_the_equal_mixture(fitted):
    ens, x, y = fitted
    each = np.stack([m.log_density(x, y) for m in ens.members_])
    np.testing.assert_allclose(ens.log_density(x, y), logsumexp(each, axis=0) - np.log(3))


def test_members_differ_and_see_resamples(fitted):
    ens, x, y = fitted
    a, b = ens.members_[0], ens.members_[1]
    assert not np.allclose(a.log_density(x, y), b.log_density(x, y))
    # a bootstrap member's centres are training pairs, repeated ones included
    xs = a.centers_x_ * a.x_scale_ + a.x_mean_
    assert all(np.min(np.abs(x - c).sum(1)) < 1e-9 for c in xs)


def test_same_seed_same_fit_and_draws():
    x, y = _data()
    e1 = BootstrapEnsemble(_lscde(), n_members=2, random_state=7).fit(x, y)
    e2 = BootstrapEnsemble(_lscde(), n_members=2, random_state=7).fit(x, y)
    e3 = BootstrapEnsemble(_lscde(), n_members=2, random_state=8).fit(x, y)
    np.testing.assert_array_equal(e1.sample(x, rng=3), e2.sample(x, rng=3))
    np.testing.assert_array_equal(e1.log_density(x, y), e2.log_density(x, y))
    assert not np.array_equal(e1.log_density(x, y), e3.log_density(x, y))
    assert not np.array_equal(e1.sample(x, rng=3), e1.sample(x, rng=4))


@pytest.mark.parametrize("make", [_lscde, lambda **kw: GaussianProcessModel(max_iter=20, **kw)])
def test_one_member_without_bootstrap_is_the_base_model(make):
    x, y = _data(80)
    ens = BootstrapEnsemble(make(), n_members=1, bootstrap=False, random_state=2).fit(x, y)
    base = make(random_state=int(ens.member_seeds_[0])).fit(x, y)
    np.testing.assert_array_equal(ens.log_density(x, y), base.log_density(x, y))
    np.testing.assert_array_equal(ens.sample(x, rng=5), base.sample(x, rng=5))


def test_rows_keep_their_member(fitted):
    """Trajectory sampling: row i draws from member i mod M at every call, so a batched
    rollout's trajectory follows one member. Members whose means are far apart make it
    visible: the draws of row i are those of its member with that member's rows."""
    ens, x, _ = fitted
    np.testing.assert_array_equal(ens.member_of_rows(7), [0, 1, 2, 0, 1, 2, 0])
    q = x[:9]
    got = ens.sample(q, rng=11)
    rng = np.random.default_rng(11)
    want = np.empty_like(got)
    for j, member in enumerate(ens.members_):
        want[j::3] = member.sample(q[j::3], rng)
    np.testing.assert_array_equal(got, want)


class _Shift:
    """A deterministic 'model' s' = s + a + offset, to tell members apart exactly."""

    def __init__(self, offset=0.0, random_state=None):
        self.offset, self.random_state = offset, random_state

    def get_params(self, deep=True):
        return {"offset": self.offset, "random_state": self.random_state}

    def set_params(self, **p):
        for k, v in p.items():
            setattr(self, k, v)
        return self

    def fit(self, X, Y):
        self.offset_ = float(np.random.default_rng(self.random_state).integers(100))
        return self

    def sample(self, X, rng):
        return X[:, :1] + X[:, 1:] + self.offset_

    def log_density(self, X, Y):
        return np.zeros(len(X))


def test_a_rollout_follows_one_member_per_episode():
    task = ContinuousChainWalk("gaussian")
    x = np.zeros((5, 2))
    ens = BootstrapEnsemble(_Shift(), n_members=3, random_state=0).fit(x, x[:, :1])
    offsets = np.array([m.offset_ for m in ens.members_])
    assert len(set(offsets)) == 3
    env = ModelEnv(ens, task.reward, task.sample_initial_states)
    ep = env.rollout(UniformBoxPolicy(-1.0, 1.0), 6, 4, np.random.default_rng(0))
    steps = ep.states[:, 1:, 0] - ep.states[:, :-1, 0] - ep.actions[:, :, 0]
    np.testing.assert_allclose(steps, np.repeat(offsets[np.arange(6) % 3, None], 4, axis=1))


def test_mixture_propagation_draws_members_at_random():
    x = np.zeros((5, 2))
    ens = BootstrapEnsemble(_Shift(), n_members=3, propagation="mixture", random_state=0)
    ens.fit(x, x[:, :1])
    who = ens.member_of_rows(300, rng=1)
    assert set(who) == {0, 1, 2}
    np.testing.assert_array_equal(who, np.random.default_rng(1).integers(3, size=300))
    offsets = np.array([m.offset_ for m in ens.members_])
    draws = ens.sample(np.zeros((300, 2)), rng=1)[:, 0]
    np.testing.assert_array_equal(draws, offsets[who])


def test_save_load_round_trip(fitted, tmp_path):
    ens, x, y = fitted
    path = tmp_path / "ens.npz"
    ens.save(path)
    back = BootstrapEnsemble.load(path)
    assert isinstance(back.members_[0], LSCDE)
    np.testing.assert_array_equal(back.member_seeds_, ens.member_seeds_)
    np.testing.assert_array_equal(back.log_density(x, y), ens.log_density(x, y))
    np.testing.assert_array_equal(back.sample(x, rng=9), ens.sample(x, rng=9))
    io.save(BootstrapEnsemble(_lscde(), n_members=2), tmp_path / "unfitted.npz")
    assert not hasattr(io.load(tmp_path / "unfitted.npz"), "members_")


def test_clone_and_params(fitted):
    ens, _, _ = fitted
    new = clone(ens)
    assert not hasattr(new, "members_") and new.n_members == 3
    assert new.estimator is not ens.estimator
    assert ens.get_params()["estimator__n_centers"] == 40
    new.set_params(estimator__n_centers=20, n_members=2)
    assert new.estimator.n_centers == 20 and ens.estimator.n_centers == 40


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"n_members": 0}, "n_members"),
        ({"n_members": 2.0}, "n_members"),
        ({"propagation": "ts1"}, "propagation"),
        ({"bootstrap": "yes"}, "bootstrap"),
    ],
)
def test_bad_parameters(kw, match):
    x, y = _data(20)
    with pytest.raises(ValueError, match=match):
        BootstrapEnsemble(_lscde(), **kw).fit(x, y)


def test_bad_inputs(fitted):
    ens, x, y = fitted
    with pytest.raises(TypeError, match="fit method"):
        BootstrapEnsemble(object()).fit(x, y)
    with pytest.raises(ValueError):
        ens.sample(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="rows"):
        ens.log_density(x[:3], y[:4])
    with pytest.raises(Exception, match="fit"):
        BootstrapEnsemble(_lscde()).sample(x)


def test_exported():
    assert "BootstrapEnsemble" in density.__all__
    assert io.CLASSES["BootstrapEnsemble"] == "statrl_drake.density.ensemble"
