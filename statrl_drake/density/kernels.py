"""Gaussian kernels and Gaussian mixtures in log space, shared by the estimators of
:mod:`statrl_drake.density` and :mod:`statrl_drake.reduction`.

A conditional density estimate of this package is, after normalisation, a Gaussian mixture
in ``y`` with input-dependent weights ``w_l(x)``; these functions compute its log-density,
Table 11.1's squared-loss criterion and draws from the weights, all from log-weights so
that a query far from every centre still gets finite numbers.
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp

__all__ = [
    "log_gauss_kernel",
    "log_mixture_density",
    "log_mixture_weights",
    "median_grid",
    "mixture_criterion",
    "sample_categorical",
    "sq_dist",
]

_LOG_2PI = np.log(2.0 * np.pi)


def sq_dist(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances ``||a_i - b_j||^2`` (clipped at 0).

    ``max(0, (||a||^2 + ||b||^2) - (2 A) B^T)`` with two ``(n, m)`` arrays, the rest in
    place (at the 9-joint size, 5,000 x 5,000, each temporary is 200 MB of memory traffic
    and fresh pages); the same operations as the one-line form, so the same numbers.
    """
    g = (2.0 * A) @ B.T
    out = np.add((A**2).sum(1)[:, None], (B**2).sum(1)[None, :])
    np.subtract(out, g, out=out)
    del g
    return np.maximum(out, 0.0, out=out)


def log_gauss_kernel(A: np.ndarray, B: np.ndarray, sigma: float) -> np.ndarray:
    """``-sq_dist(A, B) / (2 sigma^2)``, the same numbers, computed in place.

    One division by ``-2 sigma^2`` instead of a negation and a division: IEEE division is
    correctly rounded and symmetric in sign, so ``x / -c == -(x / c)`` bit for bit, with one
    pass less over the ``(n, m)`` array.
    """
    out = sq_dist(A, B)
    return np.divide(out, -2.0 * sigma**2, out=out)


def log_mixture_weights(log_k: np.ndarray, log_a: np.ndarray) -> np.ndarray:
    """Row-normalised ``log(a_l k_il) - log sum_l' a_l' k_il'``."""
    z = log_k + log_a[None, :]
    return z - logsumexp(z, axis=1, keepdims=True)


def log_mixture_density(log_w, centres, Y, width: float) -> np.ndarray:
    """``log sum_l w_il N(y_i; c_l, width^2 I)``."""
    dy = centres.shape[1]
    log_n = -sq_dist(Y, centres) / (2.0 * width**2) - dy * (0.5 * _LOG_2PI + np.log(width))
    return logsumexp(log_w + log_n, axis=1)


def mixture_criterion(log_w, centres, Y, width: float) -> float:
    """Table 11.1's error for Gaussian mixtures with weights ``exp(log_w)``.

    ``∫ (sum_l w_l N(y; c_l, s^2 I))^2 dy = w^T G w``, ``G_ll' = N(c_l; c_l', 2 s^2 I)``.
    """
    dy = centres.shape[1]
    w = np.exp(log_w)
    g = np.exp(-sq_dist(centres, centres) / (4.0 * width**2)) * (4.0 * np.pi * width**2) ** (
        -dy / 2
    )
    sq_int = np.einsum("il,il->i", w @ g, w)
    dens = np.exp(log_mixture_density(log_w, centres, Y, width))
    return float(0.5 * sq_int.mean() - dens.mean())


def sample_categorical(log_w: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One index per row with probabilities ``exp(log_w)`` (rows normalised)."""
    cdf = np.cumsum(np.exp(log_w), axis=1)
    u = rng.random(log_w.shape[0]) * cdf[:, -1]
    return np.minimum((cdf < u[:, None]).sum(axis=1), log_w.shape[1] - 1)


def median_grid(z: np.ndarray) -> np.ndarray:
    """The median pairwise distance of the rows of ``z`` times ``logspace(-1.5, 0, 9)``."""
    d2 = sq_dist(z, z)
    med = np.sqrt(np.median(d2[np.triu_indices(len(z), 1)])) if len(z) > 1 else 1.0
    return (med if med > 0 else 1.0) * np.logspace(-1.5, 0.0, 9)
