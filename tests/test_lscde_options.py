"""LSCDE options used by the ch. 11 tables: every training pair as a centre."""

from __future__ import annotations

import numpy as np
import pytest

from statrl_drake.density import LSCDE


def test_n_centers_none_uses_every_training_pair():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(70, 2))
    y = x[:, :1] + 0.3 * rng.normal(size=(70, 1))
    every = LSCDE(n_centers=None, sigma=0.5, lam=0.1).fit(x, y)
    assert every.centers_x_.shape == (70, 2)
    xs = (x - x.mean(0)) / x.std(0)
    np.testing.assert_allclose(every.centers_x_, xs)  # in order, all of them
    same = LSCDE(n_centers=70, sigma=0.5, lam=0.1).fit(x, y)
    np.testing.assert_allclose(every.alpha_, same.alpha_)
    with pytest.raises(ValueError, match="n_centers"):
        LSCDE(n_centers=0).fit(x, y)
