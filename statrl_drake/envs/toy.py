"""The one-dimensional toy task of §9.2.4.1, batched numpy, with its exact expected returns.

:class:`LinearToyTask` is the system on which the book compares REINFORCE and PGPE
(Table 9.1, Figures 9.2-9.4). Because the dynamics are linear-Gaussian and the reward is a
Gaussian bump, the expected return of a linear policy has a closed form, so the exact
gradients that the book can only approximate with ``N = 1000`` samples are available here:

- :meth:`LinearToyTask.expected_return_linear`: ``J(theta)`` of ``a = theta s`` (eq. 9.3);
- :meth:`LinearToyTask.expected_return_gaussian`: ``J(mu, sigma)`` of ``a ~ N(mu s, sigma^2)``
  (eq. 7.1);
- :meth:`LinearToyTask.expected_return_prior`: ``J(eta, tau) = E_{theta ~ N(eta, tau^2)}
  J(theta)`` (§9.1), by Gauss-Hermite quadrature, and its exact gradient
  :meth:`LinearToyTask.prior_gradient`.

:class:`LinearStateFeatures` is the linear basis ``phi(s) = s`` the book uses with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from statrl_drake.features.base import LinearStateFeatures
from statrl_drake.rollout import BatchedEnv, Sampler, check_count, check_rng

__all__ = ["LinearStateFeatures", "LinearToyTask", "ParamSampler"]

ParamSampler = Sampler
"""The one sampler protocol of :mod:`statrl_drake.rollout`: ``sample(n, rng) -> (n, B)``,
one policy-parameter vector per episode (PGPE, §9.1), e.g.
:class:`~statrl_drake.policies.GaussianPrior`."""


@dataclass(frozen=True)
class LinearToyTask(BatchedEnv):
    """The 1-D continuous task of §9.2.4.1.

    Observation
        The state ``s``, one real number (``states`` of shape ``(N, T+1, 1)``).
    Action
        One real number ``a``, unbounded (``actions`` of shape ``(N, T, 1)``).
    Dynamics
        ``s_{t+1} = s_t + a_t + eps_t`` with ``eps_t ~ N(0, noise_std^2)``, ``noise_std = 0.5``.
    Reward
        ``r_t = exp(-s_t^2 / 2 - a_t^2 / 2) + 1`` of the current state and action, so
        ``1 < r <= 2`` (the bounds Theorems 9.1-9.4 use).
    Start state
        ``s_1 ~ N(0, initial_std^2)`` with ``initial_std = 1`` (the book's standard normal).
    Episode end
        After a fixed horizon ``T`` (10, 20 or 50 in the book); discount ``gamma = 0.9``.

    Policies: ``GaussianLinearPolicy(LinearStateFeatures())`` (``a ~ N(mu s, sigma^2)``, for
    REINFORCE) and ``DeterministicLinearPolicy(LinearStateFeatures())`` (``a = theta s``), the
    latter with one ``theta`` per episode drawn by ``param_sampler`` (PGPE).
    """

    noise_std: float = 0.5
    initial_std: float = 1.0
    gamma: float = 0.9

    state_dim = 1
    action_dim = 1
    reward_bounds = (1.0, 2.0)

    def __post_init__(self) -> None:
        for name in ("noise_std", "initial_std"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"LinearToyTask.{name} must be finite and >= 0, got {value}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"LinearToyTask.gamma must be in [0, 1], got {self.gamma}")

    # --------------------------------------------------------------- dynamics
    @staticmethod
    def reward(states: np.ndarray, actions: np.ndarray, next_states=None) -> np.ndarray:
        """``r(s, a, s') = exp(-s^2/2 - a^2/2) + 1`` elementwise (``s'`` is not used)."""
        s, a = np.asarray(states, dtype=float), np.asarray(actions, dtype=float)
        return np.exp(-0.5 * (s * s + a * a)) + 1.0

    def step(self, states: np.ndarray, actions: np.ndarray, rng: np.random.Generator):
        """``s' = s + a + eps`` elementwise."""
        s, a = np.asarray(states, dtype=float), np.asarray(actions, dtype=float)
        return s + a + self.noise_std * rng.standard_normal(np.broadcast(s, a).shape)

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 1)`` start states ``s_1 ~ N(0, initial_std^2)``."""
        check_rng(rng)
        return self.initial_std * rng.standard_normal((check_count("n", n), 1))

    def episode_rewards(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``(N, T)`` rewards of ``states (N, T+1, 1)`` and ``actions (N, T, 1)``."""
        return self.reward(states[:, :-1, 0], actions[:, :, 0])

    # ------------------------------------------------------- exact quantities
    def _discounts(self, horizon: int) -> np.ndarray:
        return self.gamma ** np.arange(check_count("horizon", horizon))

    def expected_return_linear(self, theta, horizon: int) -> np.ndarray:
        """Exact ``J(theta) = E[sum_t gamma^(t-1) r_t]`` of the deterministic ``a = theta s``.

        Under ``a = theta s`` the state stays zero-mean Gaussian with variance
        ``v_1 = initial_std^2``, ``v_{t+1} = (1 + theta)^2 v_t + noise_std^2``, and
        ``E[exp(-(1 + theta^2) s^2 / 2)] = (1 + (1 + theta^2) v)^(-1/2)``. Vectorised over
        ``theta`` (any shape).
        """
        theta = np.asarray(theta, dtype=float)
        return self.expected_return_gaussian(theta, np.zeros_like(theta), horizon)

    def expected_return_gaussian(self, mu, sigma, horizon: int) -> np.ndarray:
        """Exact ``J(mu, sigma)`` of the Gaussian policy ``a ~ N(mu s, sigma^2)`` (eq. 7.1).

        ``(s_t, a_t)`` is zero-mean Gaussian with ``Var s_t = v_t``, ``a_t = mu s_t +
        sigma xi``, so ``E[exp(-(s^2 + a^2)/2)] = det(I + Cov)^(-1/2) = (1 + v (1 + mu^2) +
        sigma^2 (1 + v))^(-1/2)``, and ``v_{t+1} = (1 + mu)^2 v_t + sigma^2 + noise_std^2``.
        Vectorised over broadcastable ``mu`` and ``sigma``.
        """
        mu, sigma = np.broadcast_arrays(np.asarray(mu, float), np.asarray(sigma, float))
        v = np.full(mu.shape, self.initial_std**2)
        total = np.zeros(mu.shape)
        # An unstable closed loop (|1 + mu| > 1) overflows v to inf; the reward term is then 0.
        with np.errstate(over="ignore"):
            for discount in self._discounts(horizon):
                bump = (1.0 + v * (1 + mu * mu) + sigma * sigma * (1 + v)) ** -0.5
                total += discount * (1.0 + bump)
                v = (1.0 + mu) ** 2 * v + sigma * sigma + self.noise_std**2
        return total

    def gaussian_policy_gradient(self, mu: float, sigma: float, horizon: int) -> np.ndarray:
        """Exact ``(dJ/dmu, dJ/dsigma)`` of the Gaussian policy, by central differences of the
        closed form (step ``1e-5``: error ~1e-10, far below any sampling error)."""
        h = 1e-5
        f = self.expected_return_gaussian
        return np.array(
            [
                (f(mu + h, sigma, horizon) - f(mu - h, sigma, horizon)) / (2 * h),
                (f(mu, sigma + h, horizon) - f(mu, sigma - h, horizon)) / (2 * h),
            ],
            dtype=float,
        )

    @staticmethod
    def _normal_nodes(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
        """Composite-Simpson nodes and weights for ``E[f(z)]``, ``z ~ N(0, 1)``, on [-10, 10].

        Not Gauss-Hermite: for long horizons ``J(theta)`` bends sharply near ``|1 + theta| = 1``
        (the closed loop turns unstable there), which polynomial quadrature resolves poorly;
        a dense uniform rule with 4001 nodes agrees with adaptive quadrature to ~1e-9.
        """
        if n_nodes < 3 or n_nodes % 2 == 0:
            raise ValueError(f"n_nodes must be odd and >= 3, got {n_nodes}")
        z = np.linspace(-10.0, 10.0, n_nodes)
        w = np.ones(n_nodes)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        w *= (z[1] - z[0]) / 3.0 * np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
        return z, w

    def expected_return_prior(self, eta, tau, horizon: int, n_nodes: int = 4001) -> np.ndarray:
        """Exact ``J(eta, tau) = E_{theta ~ N(eta, tau^2)}[J(theta)]`` (§9.1).

        Quadrature over ``theta = eta + tau z`` (see :meth:`_normal_nodes`). Vectorised over
        broadcastable ``eta`` and ``tau``.
        """
        z, w = self._normal_nodes(n_nodes)
        eta, tau = np.broadcast_arrays(np.asarray(eta, float), np.asarray(tau, float))
        theta = eta[..., None] + tau[..., None] * z
        return self.expected_return_linear(theta, horizon) @ w

    def prior_gradient(self, eta: float, tau: float, horizon: int, n_nodes: int = 4001):
        """Exact ``(dJ/deta, dJ/dtau)`` of :meth:`expected_return_prior`.

        ``dJ/deta = E[J(theta) z] / tau`` and ``dJ/dtau = E[J(theta)(z^2 - 1)] / tau`` with
        ``z = (theta - eta) / tau``: the expectations of eq. (9.1)'s scores, by quadrature.
        """
        if not tau > 0:
            raise ValueError(f"tau must be positive, got {tau}")
        z, w = self._normal_nodes(n_nodes)
        j = self.expected_return_linear(eta + tau * z, horizon)
        return np.array([np.sum(w * j * z) / tau, np.sum(w * j * (z * z - 1)) / tau])

    def optimal_linear_gain(self, horizon: int) -> tuple[float, float]:
        """``(theta*, J(theta*))``: the best deterministic linear policy, by bounded search."""
        from scipy.optimize import minimize_scalar

        res = minimize_scalar(
            lambda t: -float(self.expected_return_linear(t, horizon)),
            bounds=(-3.0, 1.0),
            method="bounded",
            options={"xatol": 1e-10},
        )
        return float(res.x), float(-res.fun)
