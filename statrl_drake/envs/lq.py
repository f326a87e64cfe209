"""One-dimensional linear-quadratic tasks with exact expected returns and gradients.

:class:`LinearQuadraticTask` is ``s' = s + a (+ noise)`` with the quadratic reward
``r = -(q s^2 + c a^2)``. Under a linear policy the second moment of the state obeys a
scalar linear recursion, so the expected return, its gradient and the Fisher information of
the trajectory distribution are all exact here, which is what the estimators' tests and the
contour plot of Figure 7.4 need. Two instances:

- :func:`natural_gradient_lq`: the task of §7.3.2 (Figure 7.4), ``q = 0.5``, ``c = 0.05``,
  ``gamma = 0.95``; optimum ``(mu*, sigma*) = (-0.912, 0)``.
- :func:`peer_benchmark_lq`: the peer benchmark, ``x_1 = 10``, ``gamma = 0.9``,
  ``T = 20``, ``q = 0.9``, ``c = 0.1``; Riccati optimum ``w* = -0.899``.

The best *stationary* linear gain of the deterministic task is the same for every horizon
``T`` and equals the discounted infinite-horizon Riccati gain :meth:`riccati_gain` (checked in
the tests); it does not depend on the start-state distribution either, since every
``E[s_t^2]`` is proportional to ``E[s_1^2]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from statrl_drake.envs.toy import LinearStateFeatures
from statrl_drake.rollout import BatchedEnv, check_count, check_rng

__all__ = [
    "LinearQuadraticTask",
    "LinearStateFeatures",
    "natural_gradient_lq",
    "peer_benchmark_lq",
]


@dataclass(frozen=True)
class LinearQuadraticTask(BatchedEnv):
    """A 1-D linear-quadratic regulation task (book §7.3.2).

    Observation
        The state ``s``, one real number (``states`` of shape ``(N, T+1, 1)``).
    Action
        One real number ``a``, unbounded (``actions`` of shape ``(N, T, 1)``).
    Dynamics
        ``s_{t+1} = s_t + a_t + eps_t``, ``eps_t ~ N(0, noise_std^2)``; ``noise_std = 0`` (the
        book's deterministic transition) unless set.
    Reward
        ``r_t = -(state_cost s_t^2 + action_cost a_t^2)`` of the current state and action.
        The book prints §7.3.2's reward as "0.5 s^2 - 0.05 a", which is no regulation task
        (it rewards large states); we read it as ``-(0.5 s^2 + 0.05 a^2)``, the reading whose
        discounted Riccati gain is the book's optimum ``mu* = -0.912`` (to 4 digits).
    Start state
        ``s_1 ~ N(initial_mean, initial_std^2)`` (class default: the standard normal of
        §9.2.4.1). The start-state spread decides how much of the state's excitation comes
        from the policy's own noise, hence the shape of ``J(mu, sigma)``; see
        :func:`natural_gradient_lq` for the choice made for Figure 7.4.
    Episode end
        After a fixed horizon ``T``; discount ``gamma``.

    Policies: ``GaussianLinearPolicy(LinearStateFeatures())`` (``a ~ N(mu s, sigma^2)``,
    params ``(mu, sigma)``), ``DeterministicLinearPolicy(LinearStateFeatures())``
    (``a = w s``) or the latter with one ``w`` per episode drawn by ``param_sampler`` (PGPE).
    """

    state_cost: float = 0.5
    action_cost: float = 0.05
    gamma: float = 0.95
    initial_mean: float = 0.0
    initial_std: float = 1.0
    noise_std: float = 0.0

    state_dim = 1
    action_dim = 1

    def __post_init__(self) -> None:
        for name in ("state_cost", "action_cost", "initial_std", "noise_std"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"LinearQuadraticTask.{name} must be finite and >= 0, got {value}")
        if not math.isfinite(self.initial_mean):
            raise ValueError(
                f"LinearQuadraticTask.initial_mean must be finite, got {self.initial_mean}"
            )
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"LinearQuadraticTask.gamma must be in (0, 1], got {self.gamma}")

    # --------------------------------------------------------------- dynamics
    def reward(self, states: np.ndarray, actions: np.ndarray, next_states=None) -> np.ndarray:
        """``r(s, a, s') = -(q s^2 + c a^2)`` elementwise (``s'`` is not used)."""
        s, a = np.asarray(states, dtype=float), np.asarray(actions, dtype=float)
        return -(self.state_cost * s * s + self.action_cost * a * a)

    def step(self, states: np.ndarray, actions: np.ndarray, rng: np.random.Generator):
        """``s' = s + a + eps`` elementwise (no draw when ``noise_std = 0``)."""
        s, a = np.asarray(states, dtype=float), np.asarray(actions, dtype=float)
        if self.noise_std == 0.0:
            return s + a
        return s + a + self.noise_std * rng.standard_normal(np.broadcast(s, a).shape)

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 1)`` start states ``s_1 ~ N(initial_mean, initial_std^2)``."""
        check_rng(rng)
        n = check_count("n", n)
        if self.initial_std == 0.0:
            return np.full((n, 1), self.initial_mean)
        return self.initial_mean + self.initial_std * rng.standard_normal((n, 1))

    def episode_rewards(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``(N, T)`` rewards of ``states (N, T+1, 1)`` and ``actions (N, T, 1)``; a state
        that overflowed (an unstable closed loop) is an error, not a NaN reward."""
        if not np.all(np.isfinite(states)):
            raise FloatingPointError(
                "the state overflowed: the policy's closed loop |1 + w| is far above 1"
            )
        return self.reward(states[:, :-1, 0], actions[:, :, 0])

    # ------------------------------------------------------- exact quantities
    def riccati_gain(self) -> float:
        """The optimal gain ``w*`` of ``a = w s`` for the discounted infinite horizon.

        The scalar discounted Riccati equation ``P = q + gamma P - gamma^2 P^2 / (c + gamma P)``
        (dynamics ``s' = s + a``) is the quadratic ``gamma P^2 + (c - gamma q - gamma c) P -
        q c = 0``; its positive root gives ``w* = -gamma P / (c + gamma P)``. Noise does not
        change the gain.
        """
        q, c, g = self.state_cost, self.action_cost, self.gamma
        if c == 0.0:
            return -1.0  # dead-beat control: one step to the origin, then zero cost
        b = c - g * q - g * c
        p = (-b + math.sqrt(b * b + 4.0 * g * q * c)) / (2.0 * g)
        return -g * p / (c + g * p)

    def _moments(self, mu, sigma, horizon: int):
        """``E[s_t^2]`` for ``t = 1..T`` and its derivatives in ``mu`` and ``sigma``.

        ``m_1 = initial_mean^2 + initial_std^2``, ``m_{t+1} = (1 + mu)^2 m_t + sigma^2 +
        noise_std^2``; arrays of shape ``(T,) + broadcast(mu, sigma).shape``.
        """
        t_max = check_count("horizon", horizon)
        mu, sigma = np.broadcast_arrays(np.asarray(mu, float), np.asarray(sigma, float))
        rho = (1.0 + mu) ** 2
        m = np.empty((t_max,) + mu.shape)
        dm_mu = np.empty_like(m)
        dm_sigma = np.empty_like(m)
        m[0] = self.initial_mean**2 + self.initial_std**2
        dm_mu[0] = 0.0
        dm_sigma[0] = 0.0
        for t in range(t_max - 1):
            m[t + 1] = rho * m[t] + sigma * sigma + self.noise_std**2
            dm_mu[t + 1] = 2.0 * (1.0 + mu) * m[t] + rho * dm_mu[t]
            dm_sigma[t + 1] = rho * dm_sigma[t] + 2.0 * sigma
        return mu, sigma, m, dm_mu, dm_sigma

    def _discounts(self, horizon: int, ndim: int) -> np.ndarray:
        d = self.gamma ** np.arange(check_count("horizon", horizon))
        return d.reshape((-1,) + (1,) * ndim)

    def expected_return(self, mu, sigma, horizon: int) -> np.ndarray:
        """Exact ``J(mu, sigma)`` of ``a ~ N(mu s, sigma^2)`` over ``T`` steps (§7.1).

        ``E[r_t] = -((q + c mu^2) E[s_t^2] + c sigma^2)`` and ``J = sum_t gamma^(t-1) E[r_t]``.
        ``sigma = 0`` is the deterministic policy ``a = mu s``. Vectorised over broadcastable
        ``mu`` and ``sigma``.
        """
        mu, sigma, m, _, _ = self._moments(mu, sigma, horizon)
        q, c = self.state_cost, self.action_cost
        per_step = -((q + c * mu * mu) * m + c * sigma * sigma)
        return np.sum(self._discounts(horizon, mu.ndim) * per_step, axis=0)

    def expected_return_gradient(self, mu, sigma, horizon: int) -> np.ndarray:
        """Exact ``(dJ/dmu, dJ/dsigma)``, differentiating the moment recursion.

        Returns an array of shape ``(2,) + broadcast(mu, sigma).shape``.
        """
        mu, sigma, m, dm_mu, dm_sigma = self._moments(mu, sigma, horizon)
        q, c = self.state_cost, self.action_cost
        d = self._discounts(horizon, mu.ndim)
        g_mu = -np.sum(d * ((q + c * mu * mu) * dm_mu + 2.0 * c * mu * m), axis=0)
        g_sigma = -np.sum(d * ((q + c * mu * mu) * dm_sigma + 2.0 * c * sigma), axis=0)
        return np.stack([g_mu, g_sigma])

    def fisher_information(self, mu, sigma, horizon: int) -> np.ndarray:
        """Exact Fisher information ``F = E[grad log p(h) grad log p(h)^T]`` (§7.3.1).

        With ``a_t = mu s_t + sigma xi_t``, the step scores are ``xi_t s_t / sigma`` and
        ``(xi_t^2 - 1) / sigma``; the cross terms between steps have mean zero, so
        ``F = diag(sum_t E[s_t^2], 2 T) / sigma^2``. Returns shape ``(2, 2) + shape``.
        """
        mu, sigma, m, _, _ = self._moments(mu, sigma, horizon)
        if np.any(sigma <= 0):
            raise ValueError("the Fisher information needs sigma > 0")
        f = np.zeros((2, 2) + mu.shape)
        f[0, 0] = np.sum(m, axis=0) / sigma**2
        f[1, 1] = 2.0 * m.shape[0] / sigma**2
        return f

    def natural_gradient(self, mu, sigma, horizon: int) -> np.ndarray:
        """Exact ``F^-1 grad J`` (§7.3.1), shape ``(2,) + shape``; ``F`` is diagonal here."""
        grad = self.expected_return_gradient(mu, sigma, horizon)
        f = self.fisher_information(mu, sigma, horizon)
        return np.stack([grad[0] / f[0, 0], grad[1] / f[1, 1]])

    def expected_return_prior(self, eta, tau, horizon: int) -> np.ndarray:
        """Exact ``J(eta, tau) = E_{w ~ N(eta, tau^2)}[J(w, 0)]`` of PGPE's prior (§9.1).

        ``J(w, 0)`` is a polynomial of degree ``2T`` in ``w``, so Gauss-Hermite quadrature
        with ``T + 1`` nodes is exact (up to rounding). Vectorised over ``eta`` and ``tau``.
        """
        z, w = self._hermite(horizon, extra=0)
        eta, tau = np.broadcast_arrays(np.asarray(eta, float), np.asarray(tau, float))
        theta = eta[..., None] + tau[..., None] * z
        return self.expected_return(theta, 0.0, horizon) @ w

    def prior_gradient(self, eta: float, tau: float, horizon: int) -> np.ndarray:
        """Exact ``(dJ/deta, dJ/dtau)`` of :meth:`expected_return_prior` (eq. 9.1's mean).

        ``dJ/deta = E[J(w) z] / tau`` and ``dJ/dtau = E[J(w) (z^2 - 1)] / tau`` for
        ``w = eta + tau z``, by quadrature exact for polynomials of degree ``2T + 2``.
        """
        if not tau > 0:
            raise ValueError(f"tau must be positive, got {tau}")
        z, w = self._hermite(horizon, extra=1)
        j = self.expected_return(eta + tau * z, 0.0, horizon)
        return np.array([np.sum(w * j * z) / tau, np.sum(w * j * (z * z - 1.0)) / tau])

    @staticmethod
    def _hermite(horizon: int, extra: int) -> tuple[np.ndarray, np.ndarray]:
        n = check_count("horizon", horizon) + 1 + extra
        x, w = np.polynomial.hermite_e.hermegauss(n)
        return x, w / math.sqrt(2.0 * math.pi)


def natural_gradient_lq(**overrides) -> LinearQuadraticTask:
    """The task of §7.3.2 / Figure 7.4: ``s' = s + a``, ``r = -(0.5 s^2 + 0.05 a^2)``,
    ``gamma = 0.95``; optimum ``(mu*, sigma*) = (-0.912, 0)``.

    §7.3.2 does not give the start state; we use ``s_1 ~ N(0, 0.1^2)``. Then the state is
    excited mostly by the exploration noise ``sigma``, ``J`` is nearly flat in ``mu`` along
    ``sigma ~ 0`` and the ordinary gradient first drives ``sigma`` down and then stalls,
    the behaviour the book describes for Figure 7.4. With ``s_1 ~ N(0, 1)``
    (``initial_std=1``) the plateau is gone and plain gradient ascent converges faster than
    the natural one; experiments/fig7_4.py reports both. ``J(mu, 0)`` is maximised at the
    Riccati gain -0.9120 for every horizon and start-state spread > 0.
    """
    settings = dict(initial_std=0.1)
    settings.update(overrides)
    return LinearQuadraticTask(**settings)


def peer_benchmark_lq(**overrides) -> LinearQuadraticTask:
    """The peer-benchmark task: ``x' = x + u``, ``x_1 = 10``, ``gamma = 0.9``
    (the issue's ``T = 20``, ``N = 100``, ``u = w x``, prior ``N(0, 1)``).

    The issue gives the Riccati optimum ``w* = -0.899`` but not the cost. Cost ``x^2 + u^2``
    gives ``w* = -0.588``; ``0.9 x^2 + 0.1 u^2`` gives ``w* = -0.8991``, the issue's value. Those
    weights are MushroomRL's ``LQR.generate(dimensions=1)`` defaults (``Q = 1 - eps``,
    ``R = eps``, ``eps = 0.1``), the likely peer, so that is the reward used:
    ``r = -(0.9 x^2 + 0.1 u^2)``.
    """
    settings = dict(state_cost=0.9, action_cost=0.1, gamma=0.9, initial_mean=10.0, initial_std=0.0)
    settings.update(overrides)
    return LinearQuadraticTask(**settings)
