"""Policies: discrete policies over a linear Q-function, and linear continuous policies.

Every policy has a flat parameter vector ``params`` (settable, validated), a batched
``sample(states, rng)``, and where stochastic a batched ``log_prob(states, actions)`` and
``grad_log_prob(states, actions)`` (rows are d log pi(a_m | s_m) / d params). Discrete
actions are integer indices ``0..m-1`` of shape ``(M,)``; continuous actions are ``(M, da)``.

Policy improvement rules of §2.1.2 over ``Q(s, a) = theta^T phi(s, a)``:

- :class:`GreedyPolicy`       ``pi(a|s) = I(a = argmax_a' Q(s, a'))``
- :class:`EpsilonGreedyPolicy` ``1 - eps + eps/m`` for the greedy action, ``eps/m`` otherwise
- :class:`GibbsPolicy`        ``pi(a|s) ∝ exp(Q(s, a) / tau)``

Continuous policies of §7.1 and §9.1:

- :class:`GaussianLinearPolicy`      ``a ~ N(mu^T phi(s), sigma^2 I)`` (eq. 7.1)
- :class:`DeterministicLinearPolicy` ``a = theta^T phi(s)``
- :class:`GaussianPrior`             ``theta ~ prod_b N(eta_b, tau_b^2)``, the PGPE prior (eq. 9.2)

Ties in ``argmax`` go to the lowest action index, so greedy policies are deterministic
functions of the parameters.

Every policy here and the prior can be saved with its features and parameters
(``policy.save(path)``, ``GibbsPolicy.load(path)``; :mod:`statrl_drake.io`).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from statrl_drake.data import as_action_indices
from statrl_drake.features.base import StateActionCopy, StateFeatures, as_state_batch
from statrl_drake.io import Saveable, state_array, state_number
from statrl_drake.rollout import check_rng

__all__ = [
    "Policy",
    "DiscretePolicy",
    "GreedyPolicy",
    "EpsilonGreedyPolicy",
    "GibbsPolicy",
    "TabularPolicy",
    "UniformPolicy",
    "GaussianLinearPolicy",
    "DeterministicLinearPolicy",
    "GaussianPrior",
    "IndependentPolicies",
    "ParameterFree",
]


def _check_params(params: np.ndarray, n: int, name: str = "params") -> np.ndarray:
    p = np.array(params, dtype=float, copy=True).reshape(-1)
    if p.shape != (n,):
        raise ValueError(f"{name} has {np.size(params)} entries, expected {n}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} contains NaN or inf")
    return p


class Policy(Saveable):
    """Common interface. Subclasses set ``n_params`` and implement the ``params`` property
    (the flat parameter vector, with a setter that validates it)."""

    discrete: bool
    stochastic: bool = True
    n_params: int

    @property
    def params(self) -> np.ndarray:
        raise NotImplementedError

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def log_prob(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        raise NotImplementedError(f"{type(self).__name__} has no density")

    def grad_log_prob(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        raise NotImplementedError(f"{type(self).__name__} is not differentiable in its params")


# --------------------------------------------------------------------- discrete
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
        self._theta = _check_params(value, self.n_params, "theta")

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
        self._set_table(_check_params(value, self._table.size).reshape(self._table.shape))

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


class ParameterFree:
    """Mixin of a policy without parameters: ``n_params = 0``, an empty ``params``, and a
    ``params`` setter that accepts only an empty vector (what a search over no parameters
    writes back) and refuses anything else naming the class.

    >>> UniformPolicy(2).params = [1.0]
    Traceback (most recent call last):
    ...
    ValueError: UniformPolicy has no parameters, got 1 values
    """

    n_params = 0

    @property
    def params(self) -> np.ndarray:
        return np.zeros(0)

    @params.setter
    def params(self, value) -> None:
        if np.size(value):
            raise ValueError(
                f"{type(self).__name__} has no parameters, got {np.size(value)} values"
            )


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


# ------------------------------------------------------------------- continuous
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
        p = _check_params(value, self.n_params)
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
        self._weights = _check_params(value, self.n_params).reshape(self.n_basis, self.action_dim)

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


# ------------------------------------------------------------------------ priors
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
        p = _check_params(value, self.n_params)
        self._set(p[: self.n_dim], p[self.n_dim :])

    @property
    def eta(self) -> np.ndarray:
        """Prior means, ``(B,)`` (a copy)."""
        return self._eta.copy()

    @eta.setter
    def eta(self, value: np.ndarray) -> None:
        self._set(_check_params(value, self.n_dim, "eta"), self._tau)

    @property
    def tau(self) -> np.ndarray:
        """Prior standard deviations, ``(B,)`` (a copy)."""
        return self._tau.copy()

    @tau.setter
    def tau(self, value: np.ndarray) -> None:
        if np.ndim(value) == 0:
            value = np.full(self.n_dim, float(value))
        self._set(self._eta, _check_params(value, self.n_dim, "tau"))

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
