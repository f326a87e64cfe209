"""The ch. 8 experiments' scaled start: ``mean_scale`` and ``sigma`` scale the book's policy."""

import dataclasses

import numpy as np
from statrl_drake.experiments import _ch8, fig8_5

from statrl_drake.drake.ball_balancing import BOOK_MU


def test_initial_mean_scales_the_books_mu():
    np.testing.assert_array_equal(_ch8.initial_mean(fig8_5.Config().mean_scale), BOOK_MU)
    np.testing.assert_allclose(_ch8.initial_mean(0.1), 0.1 * BOOK_MU)


def test_scaled_run_starts_from_the_scaled_policy():
    config = dataclasses.replace(fig8_5.Config(mean_scale=0.1, sigma=0.01).quick(), n_iterations=1)
    env = _ch8.make_env(config.interpolation, config.pitch_axis_sign)
    out = _ch8.run_method("niw", env, config, seed=3)
    start = _ch8.policy_of("niw", out["params"][0])
    for part in start.policies:
        np.testing.assert_allclose(part.mu.ravel(), 0.1 * BOOK_MU)
        np.testing.assert_allclose(part.sigma, 0.01)
