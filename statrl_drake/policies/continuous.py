"""Continuous policies: linear Gaussian and deterministic policies, and independent
policies on slices of the state."""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from statrl_drake.features.base import StateFeatures
from statrl_drake.io import state_array, state_number
from statrl_drake.policies.base import Policy, check_params
from statrl_drake.rollout import check_rng

__all__ = ["DeterministicLinearPolicy", "GaussianLinearPolicy", "IndependentPolicies"]


class _LinearContinuous(Policy):
    discrete = False

    def __init__(self, features: StateFeatures, action_dim: int) -> None:
        if int(action_dim) < 1:
            raise ValueError(f"action_dim must be >= 1, got {action_dim}")
        self.features = features
        self.action_dim = int(action_dim)
        self.n_basis = features.n_features

    def mean(self, states: np.ndarray) -> np.ndarray:
        """``mu^T phi(s)``, ``(M, da)``."""
        return self.features(states) @ self._weights

    def _state(self) -> dict:
        return {"features": self.features, "action_dim": self.action_dim, "params": self.params}

    @classmethod
    def _from_state(cls, state: dict) -> _LinearContinuous:
        features = state["features"]
        if not isinstance(features, StateFeatures):
            raise ValueError("features must be state features")
        policy = cls(features, state_number(state, "action_dim", integer=True))
        policy.params = state_array(state, "params", (policy.n_params,))
        return policy

    def _check_actions(self, actions: np.ndarray, m: int) -> np.ndarray:
        a = np.asarray(actions, dtype=float)
        if a.ndim == 1 and self.action_dim == 1:
            a = a[:, None]
        if a.shape != (m, self.action_dim):
            raise ValueError(
                f"actions has shape {np.shape(actions)}, expected ({m}, {self.action_dim})"
            )
        return a


class GaussianLinearPolicy(_LinearContinuous):
    """``pi(a | s) = N(a; mu^T phi(s), sigma^2 I)``, book eq. (7.1).

    ``params = (vec(mu), sigma)`` with ``mu`` of shape ``(B, da)`` (row-major) and one shared
    standard deviation ``sigma > 0``, the parameterisation the book differentiates in §7.2.

    >>> from statrl_drake.features import LinearStateFeatures
    >>> policy = GaussianLinearPolicy(LinearStateFeatures(1), mu=[[2.0]], sigma=0.5)
    >>> policy.mean([[1.0]]), policy.params
    (array([[2.]]), array([2. , 0.5]))
    >>> round(float(policy.log_prob([[1.0]], [[2.0]])[0]), 4)  # log N(0; 0, 0.5^2)
    -0.2258
    """

    def __init__(
        self,
        features: StateFeatures,
        action_dim: int = 1,
        mu: np.ndarray | None = None,
        sigma: float = 1.0,
    ) -> None:
        super().__init__(features, action_dim)
        self.n_params = self.n_basis * self.action_dim + 1
        mu = np.zeros((self.n_basis, self.action_dim)) if mu is None else mu
        self.params = np.append(np.asarray(mu, dtype=float).ravel(), sigma)

    @property
    def params(self) -> np.ndarray:
        return np.append(self._weights.ravel(), self.sigma)

    @params.setter
    def params(self, value: np.ndarray) -> None:
        p = check_params(value, self.n_params)
        if p[-1] <= 0:
            raise ValueError(f"sigma (the last parameter) must be positive, got {p[-1]}")
        self._weights = p[:-1].reshape(self.n_basis, self.action_dim)
        self.sigma = float(p[-1])

    @property
    def mu(self) -> np.ndarray:
        return self._weights.copy()

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        rng = check_rng(rng)
        mean = self.mean(states)
        return mean + self.sigma * rng.standard_normal(mean.shape)

    def log_prob(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        mean = self.mean(states)
        a = self._check_actions(actions, mean.shape[0])
        d = a - mean
        return -0.5 * np.sum(d * d, axis=1) / self.sigma**2 - self.action_dim * (
            np.log(self.sigma) + 0.5 * np.log(2.0 * np.pi)
        )

    def grad_log_prob(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        phi = self.features(states)
        a = self._check_actions(actions, phi.shape[0])
        d = a - phi @ self._weights
        grad_mu = (phi[:, :, None] * d[:, None, :]).reshape(phi.shape[0], -1) / self.sigma**2
        grad_sigma = np.sum(d * d, axis=1) / self.sigma**3 - self.action_dim / self.sigma
        return np.concatenate([grad_mu, grad_sigma[:, None]], axis=1)


class DeterministicLinearPolicy(_LinearContinuous):
    """``a = theta^T phi(s)`` with ``theta`` of shape ``(B, da)``; ``params = vec(theta)``.

    The deterministic policies whose parameters PGPE draws from a prior (§9.1).

    >>> from statrl_drake.features import LinearStateFeatures
    >>> DeterministicLinearPolicy(LinearStateFeatures(2), theta=[1.0, -1.0]).sample([[3.0, 1.0]])
    array([[2.]])
    """

    stochastic = False

    def __init__(
        self,
        features: StateFeatures,
        action_dim: int = 1,
        theta: np.ndarray | None = None,
        action_scale=None,
    ) -> None:
        super().__init__(features, action_dim)
        self.n_params = self.n_basis * self.action_dim
        self.params = np.zeros(self.n_params) if theta is None else theta
        self._set_action_scale(action_scale)

    def _set_action_scale(self, action_scale) -> None:
        """``action_scale``: optional ``(da,)`` factors, ``a = action_scale * theta^T phi(s)``,
        so that the parameters are in units of each actuator's range (e.g. the half-widths of
        the box)."""
        self.action_scale = None
        if action_scale is not None:
            scale = np.broadcast_to(np.asarray(action_scale, dtype=float), (self.action_dim,))
            if not np.all(np.isfinite(scale) & (scale > 0)):
                raise ValueError(f"action_scale must be positive and finite, got {action_scale}")
            self.action_scale = scale.copy()

    def mean(self, states: np.ndarray) -> np.ndarray:
        a = super().mean(states)
        return a if self.action_scale is None else a * self.action_scale

    def _state(self) -> dict:
        out = super()._state()
        if self.action_scale is not None:
            out["action_scale"] = self.action_scale
        return out

    @classmethod
    def _from_state(cls, state: dict) -> DeterministicLinearPolicy:
        policy = super()._from_state(state)
        if "action_scale" in state:
            policy._set_action_scale(state_array(state, "action_scale", (policy.action_dim,)))
        return policy

    @property
    def params(self) -> np.ndarray:
        return self._weights.ravel().copy()

    @params.setter
    def params(self, value: np.ndarray) -> None:
        self._weights = check_params(value, self.n_params).reshape(self.n_basis, self.action_dim)

    def sample(self, states: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        return self.mean(states)

    def sample_with_params(self, states: np.ndarray, params: np.ndarray) -> np.ndarray:
        """Actions of ``M`` policies at once: row ``m`` uses its own parameter vector.

        ``a_m = theta_m^T phi(s_m)`` with ``theta_m = params[m]`` reshaped to ``(B, da)`` like
        :attr:`params`: how PGPE runs ``M`` episodes whose parameters were each drawn from the
        prior (§9.1). ``params`` has shape ``(M, n_params)``; the policy's own parameters are
        not used or changed.
        """
        phi = self.features(states)
        m = phi.shape[0]
        p = np.asarray(params, dtype=float)
        if p.shape != (m, self.n_params):
            raise ValueError(
                f"params has shape {np.shape(params)}, expected ({m}, {self.n_params}) "
                "(one parameter vector per state)"
            )
        a = np.einsum("mb,mbd->md", phi, p.reshape(m, self.n_basis, self.action_dim))
        return a if self.action_scale is None else a * self.action_scale


class IndependentPolicies:
    """Independent Gaussian policies, each acting on its own slice of the state.

    Subsystem ``j`` sees ``states[:, state_index[j]]`` and sets ``actions[:, action_index
    [j]]``; the joint density is the product. ``params`` concatenates the subsystems'
    parameter vectors. The book's ball balancing (§8.3) has two: one per tray axis.
    """

    discrete = False

    def __init__(
        self,
        policies: Sequence,
        state_index: Sequence[Sequence[int]],
        action_index: Sequence[Sequence[int]] | None = None,
    ) -> None:
        if len(policies) == 0 or len(policies) != len(state_index):
            raise ValueError("give one state_index per policy (and at least one policy)")
        self.policies = [copy.deepcopy(p) for p in policies]
        self.state_index = [np.asarray(s, dtype=np.int64) for s in state_index]
        if action_index is None:
            starts = np.cumsum([0] + [p.action_dim for p in self.policies])
            action_index = [range(starts[j], starts[j + 1]) for j in range(len(policies))]
        self.action_index = [np.asarray(a, dtype=np.int64) for a in action_index]
        for j, p in enumerate(self.policies):
            if self.action_index[j].size != p.action_dim:
                raise ValueError(f"action_index[{j}] has {self.action_index[j].size} entries, "
                                 f"policy {j} has action_dim {p.action_dim}")  # fmt: skip
        self.action_dim = int(sum(p.action_dim for p in self.policies))
        self.stochastic = all(getattr(p, "stochastic", True) for p in self.policies)
        self._sizes = [int(p.n_params) for p in self.policies]
        self.n_params = int(sum(self._sizes))

    def __len__(self) -> int:
        return len(self.policies)

    @property
    def params(self) -> np.ndarray:
        return np.concatenate([p.params for p in self.policies])

    @params.setter
    def params(self, value) -> None:
        v = np.asarray(value, dtype=float).reshape(-1)
        if v.shape != (self.n_params,):
            raise ValueError(f"params has {v.size} entries, expected {self.n_params}")
        start = 0
        for p, size in zip(self.policies, self._sizes, strict=True):
            p.params = v[start : start + size]
            start += size

    def _slices(self, states, actions=None):
        s = np.atleast_2d(np.asarray(states, dtype=float))
        a = None if actions is None else np.asarray(actions, dtype=float).reshape(s.shape[0], -1)
        for j, p in enumerate(self.policies):
            yield p, s[:, self.state_index[j]], None if a is None else a[:, self.action_index[j]]

    def _joint_actions(self, states, act) -> np.ndarray:
        """The actions ``act(policy_j, states_j)`` of every subsystem, in their slots."""
        s = np.atleast_2d(np.asarray(states, dtype=float))
        out = np.zeros((s.shape[0], self.action_dim))
        for j, (p, sj, _) in enumerate(self._slices(s)):
            out[:, self.action_index[j]] = act(p, sj)
        return out

    def sample(self, states, rng) -> np.ndarray:
        return self._joint_actions(states, lambda p, s: p.sample(s, rng))

    def mean(self, states) -> np.ndarray:
        return self._joint_actions(states, lambda p, s: p.mean(s))

    def log_prob(self, states, actions) -> np.ndarray:
        return sum(p.log_prob(sj, aj) for p, sj, aj in self._slices(states, actions))

    def subsystem_episodes(self, episodes, rewards: np.ndarray) -> list:
        """Each subsystem's episodes: its state and action slices, its rewards ``(K, N, T)``,
        and ``logp_behavior`` under its current policy (call right after collecting)."""
        from statrl_drake.data import Episodes
        from statrl_drake.importance import target_log_probs

        rewards = np.asarray(rewards, dtype=float)
        if rewards.shape != (len(self), episodes.n_episodes, episodes.horizon):
            raise ValueError(f"rewards has shape {rewards.shape}, expected "
                             f"{(len(self), episodes.n_episodes, episodes.horizon)}")  # fmt: skip
        out = []
        for j, p in enumerate(self.policies):
            sub = Episodes(
                states=episodes.states[..., self.state_index[j]],
                actions=np.asarray(episodes.actions)[..., self.action_index[j]],
                rewards=rewards[j],
            )
            out.append(sub.replace(logp_behavior=target_log_probs(p, sub)))
        return out
