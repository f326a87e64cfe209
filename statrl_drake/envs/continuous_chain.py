"""The continuous chain walk of §10.3.1, batched numpy, in its Gaussian and bimodal variants.

:class:`ContinuousChainWalk` is the one-dimensional task on which the book compares
model-based PGPE (with LSCDE or GP transition models) and model-free IW-PGPE
(Figures 10.1-10.7). :func:`six_gaussian_policy` is the book's policy model for it, and
:meth:`ContinuousChainWalk.true_model` exposes the true dynamics through the transition
model interface of :mod:`statrl_drake.density` (an oracle for tests and reference curves).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from statrl_drake.features.base import GaussianKernel
from statrl_drake.policies import DeterministicLinearPolicy
from statrl_drake.rollout import (
    BatchedEnv,
    check_count,
    check_rng,
)

__all__ = [
    "CHAIN_POLICY_CENTERS",
    "ContinuousChainWalk",
    "TrueChainModel",
    "six_gaussian_features",
    "six_gaussian_policy",
]

CHAIN_POLICY_CENTERS = (0.0, 2.0, 4.0, 6.0, 8.0, 10.0)
"""Centres ``c_1..c_6`` of the policy's Gaussian features (§10.3.1.1)."""

_VARIANTS = ("gaussian", "bimodal")


def six_gaussian_features() -> GaussianKernel:
    """``phi_i(s) = exp(-(s - c_i)^2 / 2)`` with ``c = (0, 2, ..., 10)`` (§10.3.1.1)."""
    return GaussianKernel(np.array(CHAIN_POLICY_CENTERS)[:, None], sigma=1.0)


def six_gaussian_policy(theta: np.ndarray | None = None) -> DeterministicLinearPolicy:
    """The book's policy ``a = sum_i theta_i exp(-(s - c_i)^2 / 2)`` (§10.3.1.1).

    The policy itself is unbounded; :class:`ContinuousChainWalk` (and
    :class:`~statrl_drake.model_based.ModelEnv` given the action box) pulls its actions back
    into ``[-5, 5]`` before they act, as the book prescribes.
    """
    return DeterministicLinearPolicy(six_gaussian_features(), action_dim=1, theta=theta)


@dataclass(frozen=True)
class ContinuousChainWalk(BatchedEnv):
    """The continuous chain walk of §10.3.1 (Figure 10.1).

    Observation
        The position ``s`` in the state box ``[0, 10]`` (``states`` of shape ``(N, T+1, 1)``).
    Action
        One real number; the executed action is the policy's pulled back into the action
        box ``[-5, 5]``, and that clipped action is what ``Episodes.actions`` records (it is
        what a transition model is fitted to).
    Dynamics
        ``variant="gaussian"``: ``s' = s + a + eps``; ``variant="bimodal"``: ``s' = s +- a +
        eps`` with the sign drawn with probability 1/2 each; ``eps ~ N(0, 0.3^2)``. A next
        state outside ``[0, 10]`` is projected back onto the box (clipped).
    Reward
        ``r(s, a, s') = 1`` if ``4 < s' < 6``, else 0 (:meth:`reward`).
    Start state
        ``s_1`` uniform on ``[0, 10]``: the book states it for the random data collection
        (§10.3.1.2) and no other; we use it for every episode.
    Episode end
        After ``T = 10`` steps; discount ``gamma = 0.99``.

    Random draws per step, in this order: the actions (stochastic policies only), the signs
    (bimodal only), then the noise.
    """

    variant: str = "gaussian"
    noise_std: float = 0.3
    gamma: float = 0.99
    horizon: int = 10

    state_dim = 1
    action_dim = 1
    state_low = np.array([0.0])
    state_high = np.array([10.0])
    action_low = np.array([-5.0])
    action_high = np.array([5.0])
    reward_low, reward_high = 4.0, 6.0

    def __post_init__(self) -> None:
        if self.variant not in _VARIANTS:
            raise ValueError(f"variant must be one of {_VARIANTS}, got {self.variant!r}")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ValueError(f"noise_std must be finite and >= 0, got {self.noise_std}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma}")
        check_count("horizon", self.horizon)

    # --------------------------------------------------------------- dynamics
    @classmethod
    def reward(cls, states, actions, next_states: np.ndarray) -> np.ndarray:
        """``r(s, a, s') = 1`` where ``4 < s' < 6``, else ``0``, elementwise over any shape
        (§10.3.1.1); ``s`` and ``a`` are not used.

        A trailing axis of size ``ds = 1`` is dropped, so ``(M, 1)`` gives ``(M,)``.
        """
        s = np.asarray(next_states, dtype=float)
        if s.ndim >= 1 and s.shape[-1] == 1:
            s = s[..., 0]
        return ((s > cls.reward_low) & (s < cls.reward_high)).astype(float)

    @classmethod
    def clip_actions(cls, actions: np.ndarray) -> np.ndarray:
        """Pull actions back into ``[-5, 5]``."""
        return np.clip(np.asarray(actions, dtype=float), cls.action_low[0], cls.action_high[0])

    @classmethod
    def clip_states(cls, states: np.ndarray) -> np.ndarray:
        """Project states onto ``[0, 10]``."""
        return np.clip(np.asarray(states, dtype=float), cls.state_low[0], cls.state_high[0])

    def step(self, states: np.ndarray, actions: np.ndarray, rng: np.random.Generator):
        """``s' = clip(s +- clip(a) + eps)`` elementwise (sign ``+`` in the Gaussian variant)."""
        s, a = np.asarray(states, dtype=float), self.clip_actions(actions)
        shape = np.broadcast(s, a).shape
        if self.variant == "bimodal":
            a = np.where(rng.random(shape) < 0.5, a, -a)
        return self.clip_states(s + a + self.noise_std * rng.standard_normal(shape))

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 1)`` start states, uniform on ``[0, 10]``."""
        check_rng(rng)
        n = check_count("n", n)
        return rng.uniform(self.state_low[0], self.state_high[0], size=(n, 1))

    def true_model(self) -> TrueChainModel:
        """The true transition law as a pre-fitted model (:class:`TrueChainModel`)."""
        return TrueChainModel(self)

    # ---------------------------------------------------------------- rollout
    @property
    def default_horizon(self) -> int:
        """The horizon of ``rollout(..., horizon=None)``: :attr:`horizon`."""
        return self.horizon

    def episode_rewards(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``(N, T)`` rewards of ``states (N, T+1, 1)`` and the applied ``actions``."""
        return self.reward(states[:, :-1], actions, states[:, 1:])


class TrueChainModel:
    """The true dynamics of a :class:`ContinuousChainWalk` behind the transition-model API.

    ``fit(X, Y)`` does nothing (returns self); ``sample(X, rng)`` draws one ``s'`` per row of
    ``X = (s, a)`` exactly as the task does (one call to :meth:`ContinuousChainWalk.step`);
    ``log_density(X, Y)`` is the log-density of the unclipped next state (a Gaussian, or the
    equal mixture of two for the bimodal variant): the clipping puts point masses at the
    box's ends, which this continuous part leaves out. An oracle model: M-PGPE with it
    isolates the policy search from model error.
    """

    def __init__(self, task: ContinuousChainWalk) -> None:
        self.task = task

    def fit(self, X: np.ndarray, Y: np.ndarray) -> TrueChainModel:
        return self

    @staticmethod
    def _split(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(X, dtype=float)
        if x.ndim != 2 or x.shape[1] != 2:
            raise ValueError(f"X has shape {np.shape(X)}, expected (n, 2) = (s, a) rows")
        return x[:, :1], x[:, 1:]

    def sample(self, X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        s, a = self._split(X)
        return self.task.step(s, a, rng)

    def log_density(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        s, a = self._split(X)
        y = np.asarray(Y, dtype=float).reshape(-1, 1)
        if y.shape[0] != s.shape[0]:
            raise ValueError(f"Y has shape {np.shape(Y)}, expected ({s.shape[0]}, 1)")
        a = self.task.clip_actions(a)
        sd = self.task.noise_std
        if sd <= 0:
            raise ValueError("log_density needs noise_std > 0 (the law is degenerate)")

        def log_normal(mean):
            z = (y - mean)[:, 0] / sd
            return -0.5 * z * z - math.log(sd) - 0.5 * math.log(2.0 * math.pi)

        if self.task.variant == "gaussian":
            return log_normal(s + a)
        return np.logaddexp(log_normal(s + a), log_normal(s - a)) - math.log(2.0)
