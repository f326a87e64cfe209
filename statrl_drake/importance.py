"""Importance weights in log space: episodic, per-decision, prior ratios, flattened, truncated.

Off-policy estimators re-weight samples drawn from a behaviour distribution ``q`` by
``w = p / q`` of the target ``p`` (book §4.1 for policy iteration, §8.2 for EM search, §9.3.1
for PGPE). For a trajectory the weight is a product over ``T`` steps
(``prod_t pi(a_t|s_t) / pi'(a_t|s_t)``), and for a policy prior it is a ratio of densities
in ``B`` dimensions; either overflows or underflows a float within a few dozen factors.
Everything here therefore stays in log space until :func:`weights` exponentiates, which
subtracts the largest log-weight first when it self-normalises.

The functions and the book's formulas:

- :func:`log_episode_weights`       ``log prod_{t=1}^T pi(a_t|s_t) / pi'(a_t|s_t)`` (§4.1.2)
- :func:`log_per_decision_weights`  ``log prod_{t'=1}^{t} ...`` for every ``t`` (§4.1.3, §8.2.2)
- :func:`log_prior_ratio`           ``log p(theta|rho) / p(theta|rho')`` (§9.3.1)
- :func:`flatten`                   ``w^nu``, the adaptive (flattened) weight of §4.2.1
- :func:`truncate`                  ``min(w, c)``, the truncation of §9.3.3 (Wawrzynski 2009)
- :func:`weights`                   ``w`` itself, optionally self-normalised to mean 1
- :func:`effective_sample_size`     Kish's ``(sum w)^2 / sum w^2``

Conventions: a log-weight of ``-inf`` is a weight of exactly 0 (the target gives the sample
zero density) and is allowed everywhere; NaN and ``+inf`` are never allowed and raise a
``ValueError`` that names the argument and the first bad index. Nothing here mutates its
inputs.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "log_episode_weights",
    "log_per_decision_weights",
    "log_prior_ratio",
    "flatten",
    "truncate",
    "weights",
    "effective_sample_size",
    "target_log_probs",
    "IMPORTANCE_SCHEMES",
    "log_step_weights",
]

IMPORTANCE_SCHEMES = ("none", "episodic", "per_decision", "adaptive")
"""Weighting schemes of the off-policy LSPI estimators, book §4.2: NIW, EIW, PIW, AIW."""


def _first_index(mask: np.ndarray) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _check_log_density(name: str, value, ndim: int) -> np.ndarray:
    """A float array of log-densities: ``-inf`` allowed (density 0), NaN / +inf not."""
    a = np.asarray(value, dtype=float)
    if a.ndim != ndim:
        expected = "(N, T)" if ndim == 2 else "(N,)"
        raise ValueError(f"{name} has shape {a.shape}, expected {expected}")
    bad = np.isnan(a) | (a == np.inf)
    if np.any(bad):
        raise ValueError(f"{name} contains NaN or +inf (first at index {_first_index(bad)})")
    return a


def _check_behavior(name: str, value, ndim: int) -> np.ndarray:
    """Behaviour log-densities must be finite: the behaviour policy produced these samples."""
    a = _check_log_density(name, value, ndim)
    if np.any(a == -np.inf):
        raise ValueError(
            f"{name} contains -inf (first at index {_first_index(a == -np.inf)}): the "
            "behaviour distribution gives zero density to a sample it produced"
        )
    return a


def _check_same_shape(target: np.ndarray, behavior: np.ndarray, names: tuple[str, str]) -> None:
    if target.shape != behavior.shape:
        raise ValueError(
            f"{names[0]} has shape {target.shape} but {names[1]} has shape {behavior.shape}; "
            "expected equal shapes"
        )


def check_log_weights(log_w, name: str = "log_w") -> np.ndarray:
    """``log_w`` as a float array of log-weights: each finite or ``-inf`` (weight 0);
    ``ValueError`` naming ``name`` for a scalar, NaN or ``+inf``."""
    a = np.asarray(log_w, dtype=float)
    if a.ndim == 0:
        raise ValueError(f"{name} must be an array of log-weights, got a scalar")
    bad = np.isnan(a) | (a == np.inf)
    if np.any(bad):
        raise ValueError(
            f"{name} contains NaN or +inf (first at index {_first_index(bad)}); "
            "log-weights must be finite or -inf (weight 0)"
        )
    return a


def _log_ratios(names: tuple[str, str], target, behavior, ndim: int) -> np.ndarray:
    """``log target - log behavior`` of two log-density arrays of ``ndim`` dimensions and one
    shape, checked and named ``names`` in errors (the target may be ``-inf``, the behaviour
    may not)."""
    t = _check_log_density(names[0], target, ndim)
    b = _check_behavior(names[1], behavior, ndim)
    _check_same_shape(t, b, names)
    return t - b


def log_episode_weights(logp_target, logp_behavior) -> np.ndarray:
    """Log of the per-episode importance weight (book §4.1.2).

    ``log w_n = sum_t (log pi(a_{t,n}|s_{t,n}) - log pi'(a_{t,n}|s_{t,n}))``: the transition
    densities cancel, so only the two policies' log-densities of the taken actions enter.

    Parameters
    ----------
    logp_target, logp_behavior : array_like, shape (N, T)
        Log-densities of each taken action under the target and the behaviour policy
        (``Episodes.logp_behavior`` holds the latter). The target may be ``-inf``; the
        behaviour may not.

    Returns
    -------
    numpy.ndarray, shape (N,)
    """
    return np.sum(
        _log_ratios(("logp_target", "logp_behavior"), logp_target, logp_behavior, 2), axis=1
    )


def log_per_decision_weights(logp_target, logp_behavior) -> np.ndarray:
    """Log of the per-decision importance weights (book §4.1.3, §8.2.2; Precup et al. 2000).

    The reward at step ``t`` depends only on actions up to ``t``, so it is weighted by the
    partial product ``prod_{t'<=t}`` of the policy ratios instead of the whole-episode one.

    Parameters
    ----------
    logp_target, logp_behavior : array_like, shape (N, T)

    Returns
    -------
    numpy.ndarray, shape (N, T)
        Column ``t`` is ``sum_{t'=1}^{t} (log pi - log pi')``; the last column equals
        :func:`log_episode_weights`.
    """
    return np.cumsum(
        _log_ratios(("logp_target", "logp_behavior"), logp_target, logp_behavior, 2), axis=1
    )


def log_prior_ratio(log_p_target, log_p_behavior) -> np.ndarray:
    """Log of the prior ratio ``w(theta_n) = p(theta_n|rho) / p(theta_n|rho')`` (§9.3.1).

    Parameters
    ----------
    log_p_target, log_p_behavior : array_like, shape (N,)
        Log prior densities of each drawn policy parameter under the target and the
        behaviour hyper-parameters.

    Returns
    -------
    numpy.ndarray, shape (N,)
    """
    return _log_ratios(("log_p_target", "log_p_behavior"), log_p_target, log_p_behavior, 1)


def flatten(log_w, nu: float) -> np.ndarray:
    """Flattened (adaptive) weights ``w^nu`` in log space, ``nu * log w`` (book §4.2.1).

    ``nu = 0`` gives weight 1 everywhere (no correction, low variance), ``nu = 1`` the plain
    importance weight (consistent, high variance). A weight of 0 stays 0 for ``nu > 0`` and
    becomes 1 for ``nu = 0`` (the convention ``0^0 = 1``).

    Parameters
    ----------
    log_w : array_like
        Log-weights (finite or ``-inf``).
    nu : float
        Flattening parameter in ``[0, 1]``.
    """
    a = check_log_weights(log_w)
    if not (np.isfinite(nu) and 0.0 <= nu <= 1.0):
        raise ValueError(f"nu must be in [0, 1], got {nu}")
    if nu == 0.0:
        return np.zeros_like(a)
    return nu * a


def truncate(log_w, c: float) -> np.ndarray:
    """Truncated weights ``min(w, c)`` in log space, ``minimum(log w, log c)`` (book §9.3.3).

    Parameters
    ----------
    log_w : array_like
        Log-weights (finite or ``-inf``).
    c : float
        The cap, ``c > 0`` (the book uses ``c = 2`` for IW-PGPE-OB on the 9-DOF humanoid).
    """
    a = check_log_weights(log_w)
    if not (np.isfinite(c) and c > 0):
        raise ValueError(f"the truncation cap c must be a positive finite number, got {c}")
    return np.minimum(a, np.log(c))


def weights(log_w, normalize: bool = False) -> np.ndarray:
    """Exponentiate log-weights, optionally self-normalising them to mean 1.

    Parameters
    ----------
    log_w : array_like
        Log-weights: finite or ``-inf`` (weight 0). NaN and ``+inf`` raise ``ValueError``.
    normalize : bool
        If False, ``exp(log_w)``; this can overflow to ``inf`` for ``log_w > ~709``, which
        raises rather than passing an infinite weight on. If True, the self-normalised
        weights ``N exp(log_w - logsumexp(log_w))`` (mean 1, computed stably for any range
        of log-weights); this needs at least one weight that is not zero.

    Returns
    -------
    numpy.ndarray
        Same shape as ``log_w``.
    """
    a = check_log_weights(log_w)
    if not normalize:
        with np.errstate(over="ignore"):
            w = np.exp(a)
        if np.any(np.isinf(w)):
            raise ValueError(
                f"exp(log_w) overflows (max log-weight {np.max(a):.4g}); use normalize=True, "
                "truncate, or flatten"
            )
        return w
    if a.size == 0:
        raise ValueError("log_w is empty: nothing to normalise")
    top = np.max(a)
    if top == -np.inf:
        raise ValueError("every weight is zero (all log-weights are -inf): cannot normalise")
    w = np.exp(a - top)
    return w * (a.size / np.sum(w))


def effective_sample_size(log_w) -> float:
    """Kish's effective sample size ``(sum_n w_n)^2 / sum_n w_n^2``, from log-weights.

    Equals ``N`` for equal weights and 1 when one weight dominates; 0.0 if every weight is 0.
    Computed as ``exp(2 logsumexp(log_w) - logsumexp(2 log_w))``, so no weight is ever
    exponentiated on its own.
    """
    a = check_log_weights(log_w).ravel()
    if a.size == 0:
        raise ValueError("log_w is empty")
    top = np.max(a)
    if top == -np.inf:
        return 0.0
    z = np.exp(a - top)
    return float(np.sum(z) ** 2 / np.sum(z * z))


def target_log_probs(policy, episodes) -> np.ndarray:
    """``log pi(a_{t,n} | s_{t,n})`` of every taken action under ``policy``, shape ``(N, T)``.

    The numerator of the weights above, for a policy with ``log_prob(states, actions)``,
    evaluated in one batched call over all ``N*T`` steps.
    """
    n, t = episodes.n_episodes, episodes.horizon
    states = episodes.states[:, :-1].reshape(n * t, episodes.state_dim)
    actions = episodes.actions.reshape(n * t, episodes.action_dim)
    if episodes.discrete:
        actions = actions[:, 0]
    logp = np.asarray(policy.log_prob(states, actions), dtype=float)
    if logp.shape != (n * t,):
        raise ValueError(f"policy.log_prob returned shape {logp.shape}, expected ({n * t},)")
    return logp.reshape(n, t)


def log_step_weights(logp_target, logp_behavior, scheme: str, nu: float = 1.0) -> np.ndarray:
    """Log of the weight each step ``(n, t)`` gets in an off-policy LSPI fit (book §4.2).

    ``scheme`` names the estimator:

    - ``"none"``: NIW, every weight 1 (log 0);
    - ``"episodic"``: EIW (§4.2.1), the whole-episode ratio ``w_{T,n}`` at every step;
    - ``"per_decision"``: PIW (§4.2.2), ``w_{t,n}``, the ratios up to step ``t``;
    - ``"adaptive"``: AIW (§4.2.3), ``(w_{t,n})^nu`` with the flattening ``nu`` in [0, 1]
      (``nu = 0`` is NIW, ``nu = 1`` is PIW).

    ``nu`` is only read by ``"adaptive"``; any other scheme with ``nu != 1`` raises, so a
    flattening cannot be silently ignored.

    Parameters
    ----------
    logp_target, logp_behavior : array_like, shape (N, T)
        Log-probabilities of the taken actions under the evaluated and the behaviour policy.

    Returns
    -------
    numpy.ndarray, shape (N, T)
    """
    if scheme not in IMPORTANCE_SCHEMES:
        raise ValueError(f"scheme must be one of {IMPORTANCE_SCHEMES}, got {scheme!r}")
    if scheme != "adaptive" and nu != 1.0:
        raise ValueError(f"nu is the flattening of scheme 'adaptive'; got nu={nu} with {scheme!r}")
    per_decision = log_per_decision_weights(logp_target, logp_behavior)
    if scheme == "none":
        return np.zeros_like(per_decision)
    if scheme == "episodic":
        return np.repeat(per_decision[:, -1:], per_decision.shape[1], axis=1)
    if scheme == "per_decision":
        return per_decision
    return flatten(per_decision, nu)
