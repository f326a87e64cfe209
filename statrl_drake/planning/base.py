"""What CEM and MPPI share: the action box, the candidates' expected returns, plans."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from statrl_drake.planning.models import BoxClip, as_open_loop

__all__ = ["Plan", "SequencePlanner"]


def check_integer(name: str, value, minimum: int = 1) -> int:
    """``value`` as an int, ``ValueError`` naming ``name`` unless it is an integer >=
    ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_positive(name: str, value) -> float:
    """``value`` as a float, ``ValueError`` naming ``name`` unless finite and positive."""
    if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Plan:
    """A planner's answer for ``N`` start states.

    Attributes
    ----------
    actions : ndarray (N, H, da)
        The planned sequences, inside the action box; ``actions[:, 0]`` is what a
        receding-horizon controller applies.
    expected_return : ndarray (N,)
        The model's estimate of each plan's return: the mean over the last iteration's
        candidates of their K-sample mean returns, weighted as the planner weights them
        (CEM: the elites; MPPI: the softmax weights).
    model_calls : int
        Rows simulated: ``N * population * n_samples * iterations`` trajectories of ``H``.
    """

    actions: np.ndarray
    expected_return: np.ndarray
    model_calls: int


class SequencePlanner:
    """Planning over action sequences of horizon ``H`` inside a box (CEM, MPPI).

    Parameters common to both
    -------------------------
    action_low, action_high : array_like (da,)
        The action box; every candidate is clipped into it before it is simulated, so the
        model sees only actions the task can apply and every plan lies in the box.
    horizon : int
        ``H``, steps per sequence.
    population : int
        Candidate sequences per iteration and start state.
    iterations : int
        Refinements of the sampling distribution per decision.
    n_samples : int
        ``K``: sampled model trajectories per candidate; its score is their mean discounted
        return, the Monte Carlo estimate of the expected return under the model's whole
        predictive distribution (a multimodal LSCDE is planned through as it is, not by its
        mean).
    gamma : float
        Discount inside the planning horizon.
    """

    def __init__(
        self,
        action_low,
        action_high,
        *,
        horizon: int,
        population: int,
        iterations: int,
        n_samples: int,
        gamma: float,
    ) -> None:
        low = np.atleast_1d(np.asarray(action_low, dtype=float))
        high = np.atleast_1d(np.asarray(action_high, dtype=float))
        if low.ndim != 1 or low.shape != high.shape:
            raise ValueError(f"action_low {low.shape} and action_high {high.shape} must be (da,)")
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low < high)):
            raise ValueError(f"the action box must be finite with low < high, got {low}, {high}")
        low.flags.writeable = high.flags.writeable = False  # the clip below keeps them
        self.action_low, self.action_high = low, high
        self.action_dim = low.size
        self._box = BoxClip(low, high)
        self.horizon = check_integer("horizon", horizon)
        self.population = check_integer("population", population)
        self.iterations = check_integer("iterations", iterations)
        self.n_samples = check_integer("n_samples", n_samples)
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        self.gamma = float(gamma)

    # ------------------------------------------------------------------ helpers
    def clip(self, actions: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``actions (..., da)`` clipped into the box (into ``out`` if given)."""
        if self._box.low is not self.action_low or self._box.high is not self.action_high:
            self._box = BoxClip(self.action_low, self.action_high)  # the box was replaced
        return self._box(np.asarray(actions, dtype=float), out=out)

    def centre(self, n: int) -> np.ndarray:
        """``(n, H, da)`` sequences at the box's centre: the default initial plan."""
        mid = 0.5 * (self.action_low + self.action_high)
        return np.broadcast_to(mid, (n, self.horizon, self.action_dim)).copy()

    def shift(self, plan: np.ndarray) -> np.ndarray:
        """The warm start for the next decision: ``plan[:, 1:]`` then its last action again."""
        p = np.asarray(plan, dtype=float)
        return np.concatenate([p[:, 1:], p[:, -1:]], axis=1)

    def _start(self, states, init) -> tuple[np.ndarray, np.ndarray]:
        s = np.asarray(states, dtype=float)
        if s.ndim == 1:
            s = s[None, :]
        if s.ndim != 2 or not np.isfinite(s).all():
            raise ValueError(f"states must be a finite (N, ds) array, got shape {np.shape(states)}")
        n = s.shape[0]
        shape = (n, self.horizon, self.action_dim)
        if init is None:
            return s, self.centre(n)
        mean = np.asarray(init, dtype=float)
        if mean.shape != shape or not np.isfinite(mean).all():
            raise ValueError(f"init has shape {mean.shape}, expected a finite {shape}")
        return s, self.clip(mean)

    def scores(self, model, states: np.ndarray, candidates: np.ndarray, rng) -> np.ndarray:
        """``(N, P)`` mean return over ``K`` model trajectories of each candidate.

        ``candidates (N, P, H, da)`` are simulated as ``N P K`` rows in one batch: row
        order start state, candidate, sample (with ``K = 1`` the candidates are passed as
        they are, without a copy).
        """
        n, p, h, da = candidates.shape
        k = self.n_samples
        rows = np.repeat(states, p * k, axis=0)
        acts = candidates.reshape(n * p, h, da)
        if k > 1:
            acts = np.repeat(acts, k, axis=0)
        r = np.asarray(model.returns(rows, acts, self.gamma, rng), dtype=float)
        if r.shape != (n * p * k,) or not np.isfinite(r).all():
            raise ValueError(f"the model returned {r.shape} returns with NaN/inf or a bad shape")
        return r.reshape(n, p) if k == 1 else r.reshape(n, p, k).mean(axis=2)

    def plan(self, model, states, rng: np.random.Generator, init=None) -> Plan:
        """Plan from ``states (N, ds)`` on ``model`` (a ModelEnv or an
        :class:`~statrl_drake.planning.models.OpenLoopModel`), starting from the sequences
        ``init (N, H, da)`` (the box centre if ``None``). All randomness from ``rng``."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy Generator, got {type(rng).__name__}")
        s, mean = self._start(states, init)
        return self._plan(as_open_loop(model), s, mean, rng)

    def _plan(self, model, states, mean, rng) -> Plan:  # pragma: no cover - abstract
        raise NotImplementedError
