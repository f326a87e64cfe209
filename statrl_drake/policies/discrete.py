"""Discrete policies: the improvement rules over a linear Q-function, tabular and uniform
policies."""

from __future__ import annotations

import numpy as np

from statrl_drake.data import as_action_indices
from statrl_drake.features.base import StateActionCopy, as_state_batch
from statrl_drake.io import state_array, state_number
from statrl_drake.policies.base import ParameterFree, Policy, check_params
from statrl_drake.rollout import check_rng

__all__ = [
    "DiscretePolicy",
    "EpsilonGreedyPolicy",
    "GibbsPolicy",
    "GreedyPolicy",
    "TabularPolicy",
    "UniformPolicy",
]


class DiscretePolicy(Policy):
    """A policy over ``n_actions`` discrete actions given by ``probabilities(states)``."""

    discrete = True
    n_actions: int

    def probabilities(self, states: np.ndarray) -> np.ndarray:
        """``pi(a | s)`` for every action, ``(M, n_actions)``."""
        raise NotImplementedError

    def _check_actions(self, actions: np.ndarray, m: int) -> np.ndarray:
        return as_action_indices(actions, m, self.n_actions)

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        rng = check_rng(rng)
        probs = self.probabilities(states)
        if probs.shape[0] == 1:
            return np.array([self._inverse_cdf(probs[0].tolist(), rng.random())], np.int64)
        cdf = np.cumsum(probs, axis=1)
        u = rng.random(probs.shape[0])[:, None]
        # Inverse-CDF sampling, vectorised; min() guards round-off at the top of the cdf.
        return np.minimum((u >= cdf).sum(axis=1), self.n_actions - 1).astype(np.int64)

    def _inverse_cdf(self, probs: list[float], u: float) -> int:
        """The batched rule below for one state, in plain floats (one Drake decision, where
        numpy's per-call cost dominates): the same uniform draw (``rng.random()`` is
        ``rng.random(1)[0]``), the cumulative sums in the same order, the same index."""
        total, index = 0.0, 0
        for p in probs:
            total += p
            index += u >= total
        return min(index, self.n_actions - 1)

    def log_prob(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        probs = self.probabilities(states)
        a = self._check_actions(actions, probs.shape[0])
        with np.errstate(divide="ignore"):
            return np.log(probs[np.arange(a.shape[0]), a])


class _QPolicy(DiscretePolicy):
    """Shared parts of the policies defined by a linear Q-function."""

    def __init__(self, features: StateActionCopy, theta: np.ndarray | None = None) -> None:
        if not isinstance(features, StateActionCopy):
            raise TypeError("features must be a StateActionCopy (state features x action set)")
        self.features = features
        self.n_actions = features.n_actions
        self.n_params = features.n_features
        self._theta = np.zeros(self.n_params)
        if theta is not None:
            self.params = theta

    @property
    def params(self) -> np.ndarray:
        return self._theta.copy()

    @params.setter
    def params(self, value: np.ndarray) -> None:
        self._theta = check_params(value, self.n_params, "theta")

    def q_values(self, states: np.ndarray) -> np.ndarray:
        return self.features.q_values(states, self._theta)

    def probabilities_from_state_features(self, phi_s: np.ndarray) -> np.ndarray:
        """``probabilities`` from precomputed ``features.state_features(states)``."""
        return self._probs_from_q(self.features.q_values_from_state_features(phi_s, self._theta))

    def probabilities(self, states: np.ndarray) -> np.ndarray:
        return self._probs_from_q(self.q_values(states))

    def log_probabilities_from_state_features(self, phi_s: np.ndarray) -> np.ndarray:
        """``log pi(a | s)`` for every action ``(M, n_actions)`` from precomputed features
        (``-inf`` where an action has probability 0)."""
        with np.errstate(divide="ignore"):
            return np.log(self.probabilities_from_state_features(phi_s))

    def _probs_from_q(self, q: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    _hyper: tuple[str, ...] = ()
    """Names of the constructor's scalar hyper-parameters (``epsilon``, ``tau``)."""

    def _state(self) -> dict:
        state = {"features": self.features, "theta": self._theta}
        return state | {name: getattr(self, name) for name in self._hyper}

    @classmethod
    def _from_state(cls, state: dict) -> _QPolicy:
        hyper = {name: state_number(state, name) for name in cls._hyper}
        return cls(state["features"], state_array(state, "theta", (None,)), **hyper)

    def greedy_actions(self, states: np.ndarray) -> np.ndarray:
        return np.argmax(self.q_values(states), axis=1)

    def _greedy_onehot(self, q: np.ndarray) -> np.ndarray:
        onehot = np.zeros_like(q)
        onehot[np.arange(q.shape[0]), np.argmax(q, axis=1)] = 1.0
        return onehot


class GreedyPolicy(_QPolicy):
    """Deterministic greedy improvement ``a = argmax_a Q(s, a)`` (§2.1.2).

    >>> from statrl_drake.features import GaussianKernel, StateActionCopy
    >>> features = StateActionCopy(GaussianKernel([1.0, 5.0, 9.0], sigma=2.0), n_actions=2)
    >>> GreedyPolicy(features, np.tile([0.0, 1.0], 3)).sample([[3.0], [8.0]])
    array([1, 1])
    """

    stochastic = False

    def _probs_from_q(self, q: np.ndarray) -> np.ndarray:
        return self._greedy_onehot(q)

    def sample(self, states: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        return self.greedy_actions(states).astype(np.int64)


class EpsilonGreedyPolicy(_QPolicy):
    """Epsilon-greedy improvement (§2.1.2), ``eps`` in ``(0, 1]``.

    >>> from statrl_drake.features import GaussianKernel, StateActionCopy
    >>> features = StateActionCopy(GaussianKernel([1.0, 5.0, 9.0], sigma=2.0), n_actions=2)
    >>> EpsilonGreedyPolicy(features, np.tile([0.0, 1.0], 3), epsilon=0.2).probabilities([[3.0]])
    array([[0.1, 0.9]])
    """

    def __init__(
        self, features: StateActionCopy, theta: np.ndarray | None = None, epsilon: float = 0.1
    ) -> None:
        if not 0.0 < epsilon <= 1.0:
            raise ValueError(f"epsilon must be in (0, 1], got {epsilon}")
        self.epsilon = float(epsilon)
        super().__init__(features, theta)

    _hyper = ("epsilon",)

    def _probs_from_q(self, q: np.ndarray) -> np.ndarray:
        return (1.0 - self.epsilon) * self._greedy_onehot(q) + self.epsilon / self.n_actions


class GibbsPolicy(_QPolicy):
    """Gibbs (softmax) improvement ``pi(a|s) ∝ exp(Q(s, a) / tau)`` (§2.1.2), ``tau > 0``.

    Differentiable in ``theta``: ``d log pi / d theta = (phi(s, a) - E_pi[phi(s, .)]) / tau``.

    >>> from statrl_drake.features import GaussianKernel, StateActionCopy
    >>> features = StateActionCopy(GaussianKernel([1.0, 5.0, 9.0], sigma=2.0), n_actions=2)
    >>> policy = GibbsPolicy(features, np.zeros(6), tau=0.5)
    >>> policy.probabilities([[3.0]])
    array([[0.5, 0.5]])
    >>> policy.sample([[3.0], [7.0]], np.random.default_rng(0)).shape
    (2,)
    """

    def __init__(
        self, features: StateActionCopy, theta: np.ndarray | None = None, tau: float = 1.0
    ) -> None:
        if not (np.isfinite(tau) and tau > 0):
            raise ValueError(f"tau must be positive, got {tau}")
        self.tau = float(tau)
        super().__init__(features, theta)

    _hyper = ("tau",)

    def _log_softmax(self, q: np.ndarray) -> np.ndarray:
        z = q / self.tau
        z = z - z.max(axis=1, keepdims=True)
        return z - np.log(np.exp(z).sum(axis=1, keepdims=True))

    def _log_probabilities(self, states: np.ndarray) -> np.ndarray:
        return self._log_softmax(self.q_values(states))

    def _probs_from_q(self, q: np.ndarray) -> np.ndarray:
        return np.exp(self._log_softmax(q))

    def log_probabilities_from_state_features(self, phi_s: np.ndarray) -> np.ndarray:
        # The log-softmax directly: never log(0) for a very unlikely action.
        return self._log_softmax(self.features.q_values_from_state_features(phi_s, self._theta))

    def log_prob(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        logp = self._log_probabilities(states)
        a = self._check_actions(actions, logp.shape[0])
        return logp[np.arange(a.shape[0]), a]

    def grad_log_prob(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        phi_s = self.features.state_features(states)
        a = self._check_actions(actions, phi_s.shape[0])
        # In the copy layout of eq. (3.1), E_pi[phi(s, .)] is phi_s (x) pi(. | s).
        probs = self.probabilities_from_state_features(phi_s)
        expected = self.features.mix_over_actions(phi_s, probs)
        return (self.features.from_state_features(phi_s, a) - expected) / self.tau


class TabularPolicy(DiscretePolicy):
    """A fixed table ``pi(a | s)`` over states labelled ``offset, offset+1, ...``.

    The tabular tasks label states as the book does (``1..n``), hence ``offset = 1``.
    ``params`` is the flattened table (settable; rows must stay distributions).

    >>> TabularPolicy.deterministic([1, 0], n_actions=2).probabilities([1, 2])
    array([[0., 1.],
           [1., 0.]])
    """

    def __init__(self, probs: np.ndarray, offset: int = 1) -> None:
        self.offset = int(offset)
        self._set_table(np.asarray(probs, dtype=float))
        self.n_params = self._table.size

    def _set_table(self, table: np.ndarray) -> None:
        if table.ndim != 2:
            raise ValueError(f"probs has shape {table.shape}, expected (n_states, n_actions)")
        if np.any(table < 0) or not np.allclose(table.sum(axis=1), 1.0, atol=1e-9):
            raise ValueError("every row of probs must be a probability distribution")
        self._table = table.copy()
        self.n_actions = table.shape[1]

    @property
    def params(self) -> np.ndarray:
        return self._table.ravel().copy()

    @params.setter
    def params(self, value: np.ndarray) -> None:
        self._set_table(check_params(value, self._table.size).reshape(self._table.shape))

    @property
    def table(self) -> np.ndarray:
        return self._table.copy()

    @classmethod
    def deterministic(cls, actions: np.ndarray, n_actions: int, offset: int = 1) -> TabularPolicy:
        """The policy taking ``actions[i]`` in the state with index ``i``."""
        a = np.asarray(actions, dtype=np.int64)
        return cls(np.eye(n_actions)[a], offset)

    def state_index(self, states: np.ndarray) -> np.ndarray:
        s = as_state_batch(states, 1)[:, 0]
        idx = np.rint(s).astype(np.int64) - self.offset
        if idx.size and (idx.min() < 0 or idx.max() >= self._table.shape[0]):
            raise ValueError(
                f"state labels must be in [{self.offset}, {self.offset + self._table.shape[0]})"
            )
        return idx

    def probabilities(self, states: np.ndarray) -> np.ndarray:
        return self._table[self.state_index(states)]

    def _state(self) -> dict:
        return {"probs": self._table, "offset": self.offset}

    @classmethod
    def _from_state(cls, state: dict) -> TabularPolicy:
        probs = state_array(state, "probs", (None, None))
        return cls(probs, state_number(state, "offset", integer=True))


class UniformPolicy(ParameterFree, DiscretePolicy):
    """Uniformly random actions, the usual exploratory behaviour policy.

    >>> UniformPolicy(4).probabilities([[1.0]])
    array([[0.25, 0.25, 0.25, 0.25]])
    """

    def __init__(self, n_actions: int) -> None:
        if int(n_actions) < 1:
            raise ValueError(f"n_actions must be >= 1, got {n_actions}")
        self.n_actions = int(n_actions)

    def probabilities(self, states: np.ndarray) -> np.ndarray:
        m = as_state_batch(states).shape[0]
        return np.full((m, self.n_actions), 1.0 / self.n_actions)

    def _state(self) -> dict:
        return {"n_actions": self.n_actions}

    @classmethod
    def _from_state(cls, state: dict) -> UniformPolicy:
        return cls(state_number(state, "n_actions", integer=True))
