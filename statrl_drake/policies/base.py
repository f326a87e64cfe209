"""The policy interface, the parameter check every policy uses, and the mixin of a policy
without parameters."""

from __future__ import annotations

import numpy as np

from statrl_drake.io import Saveable

__all__ = ["ParameterFree", "Policy", "check_params"]


def check_params(params: np.ndarray, n: int, name: str = "params") -> np.ndarray:
    """``params`` as a fresh flat float vector of ``n`` finite entries (else a ValueError
    naming ``name``)."""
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
