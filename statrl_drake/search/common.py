"""Types and small helpers shared by the policy-search learners (ch. 7-9).

- :class:`GradientEstimate`: one gradient estimate and the statistics it came with;
- :class:`SearchResult`: the per-iteration history a learning driver returns;
- :class:`SearchStep`: what every driver (REINFORCE, PGPE, RWR, M-PGPE) hands its
  ``callback`` after each update, the one callback signature ``callback(step) -> bool``;
- :func:`ascent_step`: the step rules ``theta <- theta + eps d`` (the book's) and the
  normalised one (ours, the drivers' default; see the function);
- :func:`reset_nonpositive`: the §9.2.4.3 rule for deviations an update drives below zero;
- :class:`ReuseWindow`: which past batches a sample-reuse update sees (§8.2, §9.3);
- :func:`step_scores`, :func:`optimal_baseline`, :func:`scaled_estimate`: the
  likelihood-ratio estimate REINFORCE (§7.2) and the natural gradient (§7.3) share, with its
  importance weights kept in a common scale (:func:`scaled_weights`, :func:`unscale`).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from statrl_drake import importance as _iw
from statrl_drake.data import Episodes
from statrl_drake.io import Saveable, state_array
from statrl_drake.rollout import check_count

__all__ = [
    "DEVIATION_RESET",
    "GradientEstimate",
    "SearchCallback",
    "SearchHistory",
    "SearchResult",
    "SearchStep",
    "ReuseWindow",
    "ascent_step",
    "check_reuse",
    "optimal_baseline",
    "reset_nonpositive",
    "scaled_estimate",
    "scaled_weights",
    "step_scores",
    "unscale",
]

DEVIATION_RESET = 0.05
"""§9.2.4.3: a standard deviation (``sigma`` or ``tau``) driven to ``<= 0`` is set to this."""

STEP_RULES = ("normalized", "plain")


@dataclass(frozen=True)
class GradientEstimate:
    """One policy-gradient estimate.

    Attributes
    ----------
    grad : numpy.ndarray, shape (n_params,)
        The estimated gradient (for a natural gradient, the natural direction ``F^-1 g``).
    baseline : float
        The baseline ``xi`` subtracted from the returns (0 without one).
    n_samples : int
        Number of episodes averaged.
    effective_sample_size : float
        Kish's ESS of the importance weights (``n_samples`` without weights).
    max_log_weight : float
        The largest log importance weight (0 without weights).
    per_episode : numpy.ndarray, shape (N, n_params), optional
        The terms ``w_n (R_n - xi) g_n`` whose mean is the (vanilla) gradient.
    """

    grad: np.ndarray
    baseline: float
    n_samples: int
    effective_sample_size: float
    max_log_weight: float = 0.0
    per_episode: np.ndarray | None = None

    @property
    def norm(self) -> float:
        return float(np.linalg.norm(self.grad))


@dataclass(frozen=True)
class SearchStep:
    """One update of a search driver, as its ``callback`` sees it.

    Every driver of the package (:func:`~statrl_drake.search.reinforce.reinforce`,
    :func:`~statrl_drake.search.pgpe.pgpe` and its schedules,
    :func:`~statrl_drake.search.rwr.rwr`, :func:`~statrl_drake.model_based.m_pgpe`) calls
    ``callback(step)`` after each update; a true return stops the run after it (the
    result then holds the updates made so far).

    Attributes
    ----------
    iteration : int
        Index of the update just made, from 0: row ``iteration + 1`` of
        ``SearchResult.params`` holds its result.
    current : object
        The learner's working object after the update: the policy (REINFORCE, RWR) or the
        prior over policy parameters (PGPE, M-PGPE). Read it; do not modify it.
    estimate : GradientEstimate or None
        The gradient estimate of the update (``None`` for RWR, which fits instead). PGPE's
        ``grad`` is divided by ``exp(max_log_weight)``, like ``SearchResult.gradient_norms``.
    test_return : float or None
        The return of this update's test episodes, if the driver ran any after it.
    info : dict
        Driver-specific extras (RWR: ``nu`` per subsystem and ``iwcv_scores``).
    """

    iteration: int
    current: object
    estimate: GradientEstimate | None = None
    test_return: float | None = None
    info: dict = dataclasses.field(default_factory=dict)


SearchCallback = Callable[[SearchStep], "bool | None"]
"""The one callback signature of the search drivers: ``callback(step: SearchStep)``."""


@dataclass(frozen=True)
class SearchResult(Saveable):
    """What a policy-search driver learned, one history row per iteration.

    Attributes
    ----------
    params : numpy.ndarray, shape (K + 1, n_params)
        Parameters before iteration 0 and after each of the ``K`` updates; row ``k`` is the
        policy that collected iteration ``k``'s samples.
    returns : numpy.ndarray, shape (K,)
        Mean discounted return of the episodes newly collected at each iteration.
    gradient_norms : numpy.ndarray, shape (K,)
        Euclidean norm of the update direction of each iteration: the vanilla gradient
        divided by ``exp(m)`` (``m`` the iteration's largest log-weight, 0 on-policy, so
        this is the plain norm without reuse), or the natural gradient (unscaled).
    max_log_weights : numpy.ndarray, shape (K,)
        ``m`` of each update.
    baselines : numpy.ndarray, shape (K,)
    effective_sample_sizes : numpy.ndarray, shape (K,)
    n_samples : numpy.ndarray of int, shape (K,)
        Episodes each update averaged over (``N`` on-policy, more with reuse).
    resets : numpy.ndarray of int, shape (K,)
        How many deviations the §9.2.4.3 rule reset at each update.
    test_returns : numpy.ndarray, shape (K + 1,), or None
        Mean return of fresh test episodes (never used for learning) of ``params[k]`` for
        every row of ``params``; ``None`` without test episodes.
    """

    params: np.ndarray
    returns: np.ndarray
    gradient_norms: np.ndarray
    max_log_weights: np.ndarray
    baselines: np.ndarray
    effective_sample_sizes: np.ndarray
    n_samples: np.ndarray
    resets: np.ndarray
    test_returns: np.ndarray | None = None

    @property
    def n_iterations(self) -> int:
        """``K``; smaller than requested if a callback stopped the run."""
        return int(self.returns.shape[0])

    @property
    def final_params(self) -> np.ndarray:
        return self.params[-1].copy()

    def to_dict(self) -> dict:
        """The history as JSON-ready lists (for experiment trial results)."""
        out = {
            "params": self.params.tolist(),
            "returns": self.returns.tolist(),
            "gradient_norms": self.gradient_norms.tolist(),
            "max_log_weights": self.max_log_weights.tolist(),
            "baselines": self.baselines.tolist(),
            "effective_sample_sizes": self.effective_sample_sizes.tolist(),
            "n_samples": self.n_samples.tolist(),
            "resets": self.resets.tolist(),
        }
        if self.test_returns is not None:
            out["test_returns"] = self.test_returns.tolist()
        return out

    def _state(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def _from_state(cls, state: dict) -> SearchResult:
        params = state_array(state, "params", (None, None))
        k = params.shape[0] - 1
        fields = {"params": params}
        for name in ("returns", "gradient_norms", "max_log_weights", "baselines"):
            fields[name] = state_array(state, name, (k,), finite=False)
        fields["effective_sample_sizes"] = state_array(
            state, "effective_sample_sizes", (k,), finite=False
        )
        for name in ("n_samples", "resets"):
            fields[name] = state_array(state, name, (k,), integer=True)
        if state.get("test_returns") is not None:
            fields["test_returns"] = state_array(state, "test_returns", (None,), finite=False)
        unknown = set(state) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ValueError(f"unknown fields {sorted(unknown)}")
        return cls(**fields)


class SearchHistory:
    """The rows of a :class:`SearchResult`, appended update by update as a driver runs."""

    def __init__(self, params: np.ndarray, test_return: float | None = None) -> None:
        """``params``: the parameters before the first update; ``test_return``: their test
        return (``None``: the run has no test episodes)."""
        self.params = [params]
        self.test = None if test_return is None else [test_return]
        self._rows: list[tuple] = []

    def add(self, params: np.ndarray, mean_return: float, gradient_norm: float, *,
            max_log_weight: float = 0.0, baseline: float = 0.0,
            effective_sample_size: float, n_samples: int, resets: int = 0,
            test_return: float | None = None) -> None:  # fmt: skip
        """One update's row (``test_return`` is kept if given: runs may test only some)."""
        self.params.append(params)
        self._rows.append((mean_return, gradient_norm, max_log_weight, baseline,
                           effective_sample_size, n_samples, resets))  # fmt: skip
        if test_return is not None:
            self.test.append(test_return)

    @property
    def last_test(self) -> float | None:
        """The latest test return (``None`` without test episodes)."""
        return None if self.test is None else self.test[-1]

    def result(self) -> SearchResult:
        columns = list(zip(*self._rows, strict=True)) or [()] * 7
        floats = [np.array(c, dtype=float) for c in columns[:5]]
        return SearchResult(
            params=np.array(self.params),
            returns=floats[0],
            gradient_norms=floats[1],
            max_log_weights=floats[2],
            baselines=floats[3],
            effective_sample_sizes=floats[4],
            n_samples=np.array(columns[5], dtype=np.int64),
            resets=np.array(columns[6], dtype=np.int64),
            test_returns=None if self.test is None else np.array(self.test),
        )


def ascent_step(
    direction: np.ndarray, grad: np.ndarray, learning_rate: float, rule: str = "normalized"
) -> np.ndarray:
    """The parameter change of one gradient-ascent step.

    ``rule="plain"`` is the book's ``theta <- theta + eps d`` (§7.2.1, with ``d = g``;
    §7.3.1, with ``d = F^-1 g``). ``rule="normalized"`` takes the step of length ``eps`` in
    the metric that defines ``d``: ``eps d / sqrt(g^T d)``, so that ``dtheta^T M dtheta =
    eps^2`` with ``M = I`` (then the step is ``eps g / ||g||``) or ``M = F`` (a fixed KL
    divergence per step, Kakade 2002; Peters & Schaal 2008). It is the solution of the
    constrained problems of §7.3.1, ``argmax J(theta + dtheta)`` s.t. ``dtheta^T M dtheta <=
    eps^2``, to first order. The book states no normalisation for its experiments; we use
    this one by default because the magnitudes of the compared estimators differ by orders
    of magnitude, so one learning rate can serve them all. A zero (or non-ascent) direction
    gives a zero step.

    Parameters
    ----------
    direction : numpy.ndarray
        ``d = M^-1 g``.
    grad : numpy.ndarray
        ``g`` (only used by ``"normalized"``, through ``g^T d``).
    learning_rate : float
        ``eps > 0``.
    rule : {"normalized", "plain"}
    """
    if rule not in STEP_RULES:
        raise ValueError(f"step must be one of {STEP_RULES}, got {rule!r}")
    d = np.asarray(direction, dtype=float)
    if rule == "plain":
        return learning_rate * d
    length2 = float(np.dot(np.asarray(grad, dtype=float), d))
    if not length2 > 0.0:
        return np.zeros_like(d)
    return learning_rate * d / math.sqrt(length2)


def reset_nonpositive(
    params: np.ndarray, index, value: float = DEVIATION_RESET
) -> tuple[np.ndarray, int]:
    """Set the entries ``params[index]`` that are ``<= 0`` to ``value`` (§9.2.4.3).

    The book sets a deviation parameter that "takes a negative value" to 0.05; a value of
    exactly 0 (a degenerate Gaussian) is treated the same. Returns a new array and the
    number of entries reset.
    """
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"the reset value must be positive, got {value}")
    p = np.array(params, dtype=float)
    sub = p[index]
    bad = sub <= 0
    sub = np.where(bad, value, sub)
    p[index] = sub
    return p, int(np.count_nonzero(bad))


def check_reuse(reuse) -> int | None:
    """Parse a reuse setting into a window length: ``None`` -> 1 (on-policy), ``"all"`` ->
    ``None`` (unbounded), ``k`` -> ``k`` (the last ``k`` batches, the current one included)."""
    if reuse is None:
        return 1
    if isinstance(reuse, str):
        if reuse == "all":
            return None
        raise ValueError(f"reuse must be None, 'all' or a positive integer, got {reuse!r}")
    if isinstance(reuse, bool) or not isinstance(reuse, (int, np.integer)) or reuse < 1:
        raise ValueError(f"reuse must be None, 'all' or a positive integer, got {reuse!r}")
    return int(reuse)


class ReuseWindow:
    """The batches a sample-reuse update sees: the last ``k`` (current included) or all.

    The book reuses all previous batches (§9.3.3.1) or, in high dimensions, those of the last
    5 iterations (§9.3.3.3).
    """

    def __init__(self, reuse) -> None:
        self.window = check_reuse(reuse)
        self._batches: deque = deque(maxlen=self.window)

    def add(self, batch) -> None:
        self._batches.append(batch)

    @property
    def batches(self) -> list:
        return list(self._batches)

    def __len__(self) -> int:
        return len(self._batches)


# ----------------------------------------------------------- driver arguments
BASELINES = ("none", "optimal")


def check_baseline(baseline) -> None:
    """``"none"``, ``"optimal"`` or a finite number; raise naming the value otherwise."""
    if isinstance(baseline, str):
        if baseline not in BASELINES:
            raise ValueError(f"baseline must be one of {BASELINES} or a number, got {baseline!r}")
    elif isinstance(baseline, bool) or not np.isfinite(baseline):
        raise ValueError(
            f"baseline must be one of {BASELINES} or a finite number, got {baseline!r}"
        )


positive_int = check_count


def check_gamma(gamma: float) -> float:
    """The discount ``gamma``, checked to lie in ``[0, 1]``."""
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    return float(gamma)


def check_loop_args(*, rng, n_iterations, n_episodes, horizon, gamma) -> tuple[int, int, int]:
    """Validate the generator, the counts and the discount of a search loop; return ``(K, N,
    T)`` as ints."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy Generator, got {type(rng).__name__}")
    k_max = positive_int("n_iterations", n_iterations)
    n = positive_int("n_episodes", n_episodes)
    horizon = positive_int("horizon", horizon)
    check_gamma(gamma)
    return k_max, n, horizon


def check_step_args(*, learning_rate: float, step: str, test_episodes) -> None:
    """Validate the step length and rule and the number of test episodes of a gradient
    driver."""
    if not (np.isfinite(learning_rate) and learning_rate > 0):
        raise ValueError(f"learning_rate must be a positive number, got {learning_rate}")
    ascent_step(np.zeros(1), np.zeros(1), 1.0, step)  # validates ``step``
    if isinstance(test_episodes, bool) or int(test_episodes) != test_episodes or test_episodes < 0:
        raise ValueError(f"test_episodes must be a non-negative integer, got {test_episodes!r}")


def check_driver_args(
    *,
    rng,
    n_iterations,
    n_episodes,
    horizon,
    gamma: float,
    learning_rate: float,
    baseline,
    step: str,
    truncate,
    importance: bool,
    test_episodes,
) -> tuple[int, int, int]:
    """Validate the arguments every gradient driver shares; return ``(K, N, T)`` as ints."""
    k_max, n, horizon = check_loop_args(
        rng=rng, n_iterations=n_iterations, n_episodes=n_episodes, horizon=horizon, gamma=gamma
    )
    check_step_args(learning_rate=learning_rate, step=step, test_episodes=test_episodes)
    check_baseline(baseline)
    if truncate is not None:
        if not importance:
            raise ValueError("truncate needs importance=True (it caps the weights)")
        if not (np.isfinite(truncate) and truncate > 0):
            raise ValueError(f"truncate must be a positive number, got {truncate}")
    return k_max, n, horizon


# ------------------------------------------------- likelihood-ratio estimates
def step_scores(episodes: Episodes, policy) -> np.ndarray:
    """``grad_theta log pi(a_{t,n} | s_{t,n}, theta)`` of every step, shape ``(N, T, P)``.

    One batched ``policy.grad_log_prob`` call over all ``N*T`` steps.
    """
    if not isinstance(episodes, Episodes):
        raise TypeError(f"episodes must be an Episodes batch, got {type(episodes).__name__}")
    grad_log_prob = getattr(policy, "grad_log_prob", None)
    if grad_log_prob is None:
        raise TypeError(f"{type(policy).__name__} has no grad_log_prob: REINFORCE needs one")
    n, t = episodes.n_episodes, episodes.horizon
    states = episodes.states[:, :-1].reshape(n * t, episodes.state_dim)
    actions = episodes.actions.reshape(n * t, episodes.action_dim)
    if episodes.discrete:
        actions = actions[:, 0]
    scores = np.asarray(grad_log_prob(states, actions), dtype=float)
    if scores.ndim != 2 or scores.shape[0] != n * t:
        raise ValueError(f"grad_log_prob returned shape {scores.shape}, expected ({n * t}, P)")
    if not np.all(np.isfinite(scores)):
        raise FloatingPointError("grad_log_prob returned NaN or inf (is sigma ~ 0?)")
    return scores.reshape(n, t, -1)


def optimal_baseline(returns, scores, weights=None) -> float:
    """The variance-minimising constant baseline (§7.2.2; the IW form of §9.3.2).

    ``xi* = sum_n w_n^2 R_n ||g_n||^2 / sum_n w_n^2 ||g_n||^2`` (``w = 1`` on-policy); 0 if
    every ``w_n ||g_n||`` is zero.

    Parameters
    ----------
    returns : array_like, shape (N,)
    scores : array_like, shape (N, P)
        ``g_n``, the per-episode sums of the step scores.
    weights : array_like, shape (N,), optional
        Importance weights, in any common scale (the ratio does not depend on it).
    """
    r = np.asarray(returns, dtype=float)
    g = np.asarray(scores, dtype=float)
    c = np.einsum("np,np->n", g, g)
    if weights is not None:
        w = np.asarray(weights, dtype=float)
        c = w * w * c
    total = float(np.sum(c))
    return float(c @ r / total) if total > 0 else 0.0


def scaled_weights(log_weights, n: int):
    """Weights divided by ``exp(m)``, ``m`` the largest log-weight, so all lie in [0, 1].

    Returns ``(w_scaled, m, ess)``; ``(ones, 0, N)`` without weights.
    """
    if log_weights is None:
        return np.ones(n), 0.0, float(n)
    lw = np.asarray(log_weights, dtype=float)
    if lw.shape != (n,):
        raise ValueError(f"log_weights has shape {lw.shape}, expected ({n},), one per episode")
    m = float(np.max(_iw.check_log_weights(lw, "log_weights")))
    if m == -np.inf:
        return np.zeros(n), m, 0.0
    return np.exp(lw - m), m, _iw.effective_sample_size(lw)


def scaled_estimate(episodes, policy, gamma, baseline, log_weights):
    """The estimate with weights scaled by ``exp(-m)``: ``(terms, xi, per_step, w, m, ess)``.

    ``terms.mean(0) * exp(m)`` is the gradient; ``per_step`` are the ``(N, T, P)`` step
    scores and ``w`` the scaled weights. The optimal baseline is a ratio of weighted sums,
    unchanged by the common scale.
    """
    check_baseline(baseline)
    if not isinstance(episodes, Episodes):
        raise TypeError(f"episodes must be an Episodes batch, got {type(episodes).__name__}")
    returns = episodes.returns(gamma)
    per_step = step_scores(episodes, policy)
    scores = per_step.sum(axis=1)
    w, m, ess = scaled_weights(log_weights, episodes.n_episodes)
    if baseline == "none":
        xi = 0.0
    elif baseline == "optimal":
        xi = optimal_baseline(returns, scores, w)
    else:
        xi = float(baseline)
    terms = (w * (returns - xi))[:, None] * scores
    return terms, xi, per_step, w, m, ess


def unscale(array: np.ndarray, m: float, what: str) -> np.ndarray:
    if m == 0.0 or m == -np.inf:
        return array if m == 0.0 else np.zeros_like(array)
    with np.errstate(over="ignore"):
        out = array * math.exp(min(m, 1000.0)) if m < 709.0 else np.full_like(array, np.inf)
    if not np.all(np.isfinite(out)):
        raise ValueError(
            f"the importance-weighted {what} overflows (largest log-weight {m:.4g}); truncate "
            "the weights (importance.truncate) or use a smaller reuse window"
        )
    return out
