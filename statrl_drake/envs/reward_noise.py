"""Outliers in observed rewards: the Laplacian noise model of book §6.3.

The book's acrobot reads its reward from an estimated height, and models the estimation
error as Laplacian noise added to the reward of a sample with probability ``prob``: the
Laplace density ``exp(-|x| / b) / (2 b)`` has standard deviation ``b sqrt(2)``, so the
book's standard deviation 2 is ``b = sqrt(2)``. Its tails are heavier than a Gaussian's of
the same spread, which is what produces the occasional outlier (Fig. 6.4).
"""

from __future__ import annotations

import numpy as np

__all__ = ["laplacian_outliers"]


def laplacian_outliers(
    rewards: np.ndarray,
    rng: np.random.Generator,
    prob: float = 0.1,
    std: float = 2.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Rewards with Laplacian noise (mean 0, standard deviation ``std``) added w.p. ``prob``.

    Returns ``(noisy, hit)``: a new array of the rewards' shape and the boolean mask of the
    entries that received noise. ``prob = 0`` or ``std = 0`` returns an exact copy.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy Generator, got {type(rng).__name__}")
    if not 0.0 <= prob <= 1.0:
        raise ValueError(f"prob must be in [0, 1], got {prob}")
    if not (np.isfinite(std) and std >= 0):
        raise ValueError(f"std must be a finite number >= 0, got {std}")
    r = np.asarray(rewards, dtype=float)
    hit = rng.random(r.shape) < prob
    noise = rng.laplace(0.0, std / np.sqrt(2.0), size=r.shape)
    return np.where(hit, r + noise, r), hit
