"""Gaussian kernels over states and their copy over a discrete action set.

Every feature maps a batch of states ``(M, ds)`` to a design matrix ``(M, p)`` in one numpy
expression; nothing here loops over samples in Python (per-sample feature calls are what
make other LSPI implementations slow).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from statrl_drake.data import as_action_indices
from statrl_drake.io import Saveable, state_array, state_number

__all__ = [
    "StateFeatures",
    "GaussianKernel",
    "ConstantFeature",
    "LinearStateFeatures",
    "FeatureConcat",
    "StateActionCopy",
    "gaussian_grid_centers",
]


def as_state_batch(states: np.ndarray, state_dim: int | None = None) -> np.ndarray:
    """Coerce ``states`` to a float ``(M, ds)`` array, checking ``ds`` when given."""
    s = np.asarray(states, dtype=float)
    if s.ndim == 1:
        s = s[:, None] if state_dim in (None, 1) else s[None, :]
    if s.ndim != 2:
        raise ValueError(f"states has shape {s.shape}, expected (M, ds)")
    if state_dim is not None and s.shape[1] != state_dim:
        raise ValueError(f"states has {s.shape[1]} columns, expected ds = {state_dim}")
    return s


class StateFeatures(Saveable):
    """Base class: ``phi(states) -> (M, n_features)``.

    The features of this module can be saved with their policy (:mod:`statrl_drake.io`).
    """

    n_features: int
    state_dim: int | None = None

    def __call__(self, states: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


class GaussianKernel(StateFeatures):
    """Ordinary Gaussian kernels ``K(s, c_j) = exp(-||x(s) - c_j||^2 / (2 sigma^2))`` (§3.1.2).

    Parameters
    ----------
    centers:
        ``(p, d)`` kernel centres ``c_j`` (a 1-D array is read as ``d = 1``).
    sigma:
        Kernel width ``sigma > 0`` (the book's standard deviation; ``sigma^2`` is the variance
        parameter).
    transform:
        Optional batched map ``x(s)`` from states ``(M, ds)`` to the space of the centres
        ``(M, d)``, e.g. a maze cell label to its grid coordinates, or an angle to its wrapped
        value. ``None`` uses the state itself.

    Examples
    --------
    >>> GaussianKernel([0.0, 1.0], sigma=1.0)([[0.0]])
    array([[1.        , 0.60653066]])
    """

    def __init__(
        self,
        centers: np.ndarray,
        sigma: float,
        transform: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        c = np.asarray(centers, dtype=float)
        if c.ndim == 1:
            c = c[:, None]
        if c.ndim != 2 or c.shape[0] == 0:
            raise ValueError(f"centers has shape {c.shape}, expected (p, d) with p >= 1")
        if not np.all(np.isfinite(c)):
            raise ValueError("centers contains NaN or inf")
        if not (np.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be a positive finite number, got {sigma}")
        self.centers = c
        self.sigma = float(sigma)
        self.transform = transform
        self.n_features = c.shape[0]
        self.state_dim = None if transform is not None else c.shape[1]

    def __call__(self, states: np.ndarray) -> np.ndarray:
        s = as_state_batch(states, self.state_dim)
        x = self.transform(s) if self.transform is not None else s
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            x = x[:, None]
        if x.shape[1] != self.centers.shape[1]:
            raise ValueError(
                f"transformed states have {x.shape[1]} columns, centres have "
                f"{self.centers.shape[1]}"
            )
        # ||x - c||^2 expanded, in place to keep one (M, p) temporary; clip the tiny
        # negatives that cancellation can produce.
        sq = x @ (-2.0 * self.centers.T)
        sq += np.einsum("ij,ij->i", x, x)[:, None]
        sq += np.einsum("ij,ij->i", self.centers, self.centers)[None, :]
        np.maximum(sq, 0.0, out=sq)
        sq *= -1.0 / (2.0 * self.sigma**2)
        return np.exp(sq, out=sq)

    def with_sigma(self, sigma: float) -> GaussianKernel:
        """The same centres with another width (for CV over the kernel width, §2.2.4)."""
        return GaussianKernel(self.centers, sigma, self.transform)

    def _state(self) -> dict:
        if self.transform is not None:
            raise TypeError(
                "a GaussianKernel with a transform (a Python function) cannot be saved; "
                "save one over the transformed states instead"
            )
        return {"centers": self.centers, "sigma": self.sigma}

    @classmethod
    def _from_state(cls, state: dict) -> GaussianKernel:
        return cls(state_array(state, "centers", (None, None)), state_number(state, "sigma"))

    def __repr__(self) -> str:
        return f"GaussianKernel(p={self.n_features}, sigma={self.sigma:g})"


class LinearStateFeatures(StateFeatures):
    """The linear basis ``phi(s) = s`` (``n_features = ds``), used with the toy and LQ tasks
    (§7.2.3, §7.3.2, §9.2.3) and the humanoid (§9.3.3.1); optionally standardised,
    ``phi(s) = (s - offset) / scale`` (a robot of one's own, whose coordinates have
    different units and ranges).

    >>> LinearStateFeatures(2)([[1.0, 2.0]])
    array([[1., 2.]])
    >>> LinearStateFeatures(2, offset=[1.0, 0.0], scale=[2.0, 4.0])([[3.0, 2.0]])
    array([[1. , 0.5]])
    """

    def __init__(self, state_dim: int = 1, offset=None, scale=None) -> None:
        if isinstance(state_dim, bool) or int(state_dim) != state_dim or state_dim < 1:
            raise ValueError(f"state_dim must be a positive integer, got {state_dim}")
        self.state_dim = int(state_dim)
        self.n_features = self.state_dim
        self.offset = None if offset is None else self._vector("offset", offset)
        self.scale = None if scale is None else self._vector("scale", scale)
        if self.scale is not None and np.any(self.scale <= 0):
            raise ValueError(f"scale must be positive, got {self.scale}")

    def _vector(self, name: str, value) -> np.ndarray:
        v = np.broadcast_to(np.asarray(value, dtype=float), (self.state_dim,)).copy()
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be finite, got {value!r}")
        return v

    def __call__(self, states: np.ndarray) -> np.ndarray:
        x = as_state_batch(states, self.state_dim).copy()
        if self.offset is not None:
            x -= self.offset
        if self.scale is not None:
            x /= self.scale
        return x

    def _state(self) -> dict:
        out: dict = {"state_dim": self.state_dim}
        if self.offset is not None:
            out["offset"] = self.offset
        if self.scale is not None:
            out["scale"] = self.scale
        return out

    @classmethod
    def _from_state(cls, state: dict) -> LinearStateFeatures:
        dim = state_number(state, "state_dim", integer=True)
        extra = {k: state_array(state, k, (dim,)) for k in ("offset", "scale") if k in state}
        return cls(dim, **extra)

    def __repr__(self) -> str:
        standardised = ", standardised" if self.offset is not None or self.scale is not None else ""
        return f"LinearStateFeatures(state_dim={self.state_dim}{standardised})"


class ConstantFeature(StateFeatures):
    """The constant feature ``phi(s) = 1`` (a bias, as in the 12-basis set of §5.1.5).

    >>> ConstantFeature()([[1.0], [2.0]])
    array([[1.],
           [1.]])
    """

    n_features = 1

    def __call__(self, states: np.ndarray) -> np.ndarray:
        s = as_state_batch(states)
        return np.ones((s.shape[0], 1))

    def _state(self) -> dict:
        return {}

    @classmethod
    def _from_state(cls, state: dict) -> ConstantFeature:
        return cls()

    def __repr__(self) -> str:
        return "ConstantFeature()"


class FeatureConcat(StateFeatures):
    """Columns of several state features side by side.

    >>> FeatureConcat([GaussianKernel([0.0], 1.0), ConstantFeature()])([[0.0]])
    array([[1., 1.]])
    """

    def __init__(self, parts: Sequence[StateFeatures]) -> None:
        if not parts:
            raise ValueError("FeatureConcat needs at least one feature")
        self.parts = list(parts)
        self.n_features = sum(p.n_features for p in self.parts)

    def __call__(self, states: np.ndarray) -> np.ndarray:
        return np.concatenate([p(states) for p in self.parts], axis=1)

    def with_sigma(self, sigma: float) -> FeatureConcat:
        return FeatureConcat(
            [p.with_sigma(sigma) if hasattr(p, "with_sigma") else p for p in self.parts]
        )

    def _state(self) -> dict:
        return {"parts": self.parts}

    @classmethod
    def _from_state(cls, state: dict) -> FeatureConcat:
        parts = state["parts"]
        if not isinstance(parts, list) or not all(isinstance(p, StateFeatures) for p in parts):
            raise ValueError("parts must be a list of state features")
        return cls(parts)

    def __repr__(self) -> str:
        return f"FeatureConcat({self.parts!r})"


class StateActionCopy(Saveable):
    """State features copied over a discrete action set, book eq. (3.1).

    ``phi_{i + (j-1) m}(s, a) = I(a = a^(i)) K(s, c^(j))`` for action ``i = 1..m`` and state
    feature ``j = 1..p``: zero-based column ``j * m + i``. ``n_features = m p``.

    >>> StateActionCopy(GaussianKernel([0.0, 1.0], 1.0), n_actions=2)([[0.0]], [1])
    array([[0.        , 1.        , 0.        , 0.60653066]])
    """

    def __init__(self, state_features: StateFeatures, n_actions: int) -> None:
        if int(n_actions) < 1:
            raise ValueError(f"n_actions must be >= 1, got {n_actions}")
        self.state_features = state_features
        self.n_actions = int(n_actions)
        self.n_features = state_features.n_features * self.n_actions

    def from_state_features(self, phi_s: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``phi(s, a)`` from precomputed state features ``phi_s (M, p)``."""
        m, p = phi_s.shape
        a = as_action_indices(actions, m, self.n_actions)
        out = np.zeros((m, p, self.n_actions))
        out[np.arange(m), :, a] = phi_s
        return out.reshape(m, p * self.n_actions)

    def __call__(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Design matrix ``(M, m p)`` of ``phi(s, a)``."""
        return self.from_state_features(self.state_features(states), actions)

    def all_actions_from_state_features(self, phi_s: np.ndarray) -> np.ndarray:
        """``phi(s, a)`` for every action, ``(M, m, m p)``, from ``phi_s (M, p)``."""
        m, p = phi_s.shape
        eye = np.eye(self.n_actions)
        # out[k, i, j*m + l] = phi_s[k, j] * I(i == l)
        return np.einsum("kj,il->kijl", phi_s, eye).reshape(m, self.n_actions, p * self.n_actions)

    def mix_over_actions(self, phi_s: np.ndarray, probs: np.ndarray) -> np.ndarray:
        """``E_{a ~ probs}[phi(s, a)]`` per row, ``(M, m p)``, from ``phi_s`` and ``probs``."""
        return (phi_s[:, :, None] * probs[:, None, :]).reshape(phi_s.shape[0], -1)

    def all_actions(self, states: np.ndarray) -> np.ndarray:
        """``phi(s, a)`` for every action ``a``: ``(M, m, m p)``."""
        return self.all_actions_from_state_features(self.state_features(states))

    def q_values(self, states: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """``Q(s, a) = theta^T phi(s, a)`` for every action, ``(M, m)``, without the big tensor."""
        return self.q_values_from_state_features(self.state_features(states), theta)

    def q_values_from_state_features(self, phi_s: np.ndarray, theta: np.ndarray) -> np.ndarray:
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.n_features,):
            raise ValueError(f"theta has shape {theta.shape}, expected ({self.n_features},)")
        return phi_s @ theta.reshape(self.state_features.n_features, self.n_actions)

    def _state(self) -> dict:
        return {"state_features": self.state_features, "n_actions": self.n_actions}

    @classmethod
    def _from_state(cls, state: dict) -> StateActionCopy:
        if not isinstance(state["state_features"], StateFeatures):
            raise ValueError("state_features must be state features")
        return cls(state["state_features"], state_number(state, "n_actions", integer=True))

    def __repr__(self) -> str:
        return f"StateActionCopy({self.state_features!r}, n_actions={self.n_actions})"


def gaussian_grid_centers(*axes: Sequence[float]) -> np.ndarray:
    """Centres on the Cartesian grid of the given 1-D axes, ``(prod len, len(axes))``."""
    mesh = np.meshgrid(*[np.asarray(a, dtype=float) for a in axes], indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)
