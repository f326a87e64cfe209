"""The Gaussian prior over policy parameters that PGPE searches (§9.1)."""

from __future__ import annotations

import numpy as np

from statrl_drake.io import Saveable, state_array
from statrl_drake.policies.base import check_params
from statrl_drake.rollout import check_rng

__all__ = ["GaussianPrior"]


class GaussianPrior(Saveable):
    """Independent Gaussian prior over policy parameters, book eq. (9.2).

    ``p(theta | eta, tau) = prod_b N(theta_b; eta_b, tau_b^2)`` with hyper-parameter
    ``rho = (eta, tau)``: prior means ``eta`` and prior standard deviations ``tau > 0``, one
    per policy parameter. PGPE (§9.2) draws one ``theta`` per episode from it and follows the
    gradient of the expected return with respect to ``rho``.

    Parameters
    ----------
    eta : array_like, shape (B,)
        Prior means.
    tau : float or array_like, shape (B,)
        Prior standard deviations, all positive; a scalar is used for every parameter.

    Attributes
    ----------
    n_dim : int
        ``B``, the number of policy parameters.
    n_params : int
        ``2 B``, the size of ``params = (eta, tau)``.

    Examples
    --------
    >>> prior = GaussianPrior([0.0, 1.0], tau=0.1)
    >>> prior.sample(3, np.random.default_rng(0)).shape, prior.params
    ((3, 2), array([0. , 1. , 0.1, 0.1]))
    """

    def __init__(self, eta: np.ndarray, tau: float | np.ndarray = 1.0) -> None:
        eta = np.array(eta, dtype=float, copy=True).reshape(-1)
        if eta.size == 0:
            raise ValueError("eta must have at least one entry")
        self.n_dim = eta.size
        self.n_params = 2 * self.n_dim
        tau = np.asarray(tau, dtype=float)
        tau = np.full(self.n_dim, float(tau)) if tau.ndim == 0 else tau.reshape(-1)
        if tau.size != self.n_dim:
            raise ValueError(f"tau has {tau.size} entries, expected 1 or {self.n_dim} like eta")
        self.params = np.concatenate([eta, tau])

    # ------------------------------------------------------------ parameters
    @property
    def params(self) -> np.ndarray:
        """``(eta, tau)`` concatenated, shape ``(2 B,)`` (a copy)."""
        return np.concatenate([self._eta, self._tau])

    @params.setter
    def params(self, value: np.ndarray) -> None:
        p = check_params(value, self.n_params)
        self._set(p[: self.n_dim], p[self.n_dim :])

    @property
    def eta(self) -> np.ndarray:
        """Prior means, ``(B,)`` (a copy)."""
        return self._eta.copy()

    @eta.setter
    def eta(self, value: np.ndarray) -> None:
        self._set(check_params(value, self.n_dim, "eta"), self._tau)

    @property
    def tau(self) -> np.ndarray:
        """Prior standard deviations, ``(B,)`` (a copy)."""
        return self._tau.copy()

    @tau.setter
    def tau(self, value: np.ndarray) -> None:
        if np.ndim(value) == 0:
            value = np.full(self.n_dim, float(value))
        self._set(self._eta, check_params(value, self.n_dim, "tau"))

    def _set(self, eta: np.ndarray, tau: np.ndarray) -> None:
        if np.any(tau <= 0):
            bad = int(np.argmax(tau <= 0))
            raise ValueError(
                f"tau must be positive (prior standard deviations), got tau[{bad}] = {tau[bad]}"
            )
        self._eta = np.array(eta, dtype=float)
        self._tau = np.array(tau, dtype=float)

    def copy(self) -> GaussianPrior:
        return GaussianPrior(self._eta, self._tau)

    def _state(self) -> dict:
        return {"eta": self._eta, "tau": self._tau}

    @classmethod
    def _from_state(cls, state: dict) -> GaussianPrior:
        eta = state_array(state, "eta", (None,))
        return cls(eta, state_array(state, "tau", eta.shape))

    @classmethod
    def from_params(cls, params: np.ndarray) -> GaussianPrior:
        """The prior whose ``params`` are ``(eta, tau)`` (a row of a PGPE history)."""
        p = np.asarray(params, dtype=float).reshape(-1)
        if p.size == 0 or p.size % 2:
            raise ValueError(f"params has {p.size} entries, expected 2 B = (eta, tau)")
        return cls(p[: p.size // 2], p[p.size // 2 :])

    # --------------------------------------------------------------- density
    def _check_thetas(self, thetas: np.ndarray) -> np.ndarray:
        t = np.asarray(thetas, dtype=float)
        if t.ndim == 1 and self.n_dim == 1:
            t = t[:, None]
        if t.ndim != 2 or t.shape[1] != self.n_dim:
            raise ValueError(f"thetas has shape {np.shape(thetas)}, expected (n, {self.n_dim})")
        return t

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` parameter vectors ``theta ~ p(theta | eta, tau)``, shape ``(n, B)``.

        The sampler protocol of every rollout (:class:`statrl_drake.rollout.Sampler`): pass
        the prior as ``param_sampler``; a Drake env draws ``sample(1, episode_rng)[0]`` per
        episode, a batched numpy env ``sample(N, rng)`` once.
        """
        rng = check_rng(rng)
        if int(n) != n or n < 0:
            raise ValueError(f"n must be a non-negative integer, got {n}")
        return self._eta + self._tau * rng.standard_normal((int(n), self.n_dim))

    def log_prob(self, thetas: np.ndarray) -> np.ndarray:
        """``log p(theta_n | eta, tau)`` for each row of ``thetas (n, B)``, shape ``(n,)``."""
        z = (self._check_thetas(thetas) - self._eta) / self._tau
        return -0.5 * np.einsum("nb,nb->n", z, z) - (
            np.sum(np.log(self._tau)) + 0.5 * self.n_dim * np.log(2.0 * np.pi)
        )

    def grad_log_prob(self, thetas: np.ndarray) -> np.ndarray:
        """Score ``d log p(theta_n | rho) / d rho``, shape ``(n, 2 B)`` (§9.2.1).

        Columns ``0..B-1`` are ``d/d eta_b = (theta_b - eta_b) / tau_b^2`` and columns
        ``B..2B-1`` are ``d/d tau_b = ((theta_b - eta_b)^2 - tau_b^2) / tau_b^3``.
        """
        d = self._check_thetas(thetas) - self._eta
        inv_tau2 = 1.0 / self._tau**2
        return np.concatenate([d * inv_tau2, (d * d * inv_tau2 - 1.0) / self._tau], axis=1)

    def __repr__(self) -> str:
        return f"GaussianPrior(B={self.n_dim}, eta={self._eta!r}, tau={self._tau!r})"
