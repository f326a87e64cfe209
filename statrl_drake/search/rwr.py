"""EM-based policy search: reward-weighted regression, with and without sample reuse (ch. 8).

The Gaussian policy ``pi(a|s) = N(a; mu^T phi(s), sigma^2)`` (§8.1) is updated by maximising
the EM lower bound of the expected return, which for roll-outs ``h_n`` from the current
policy is a weighted least-squares fit (reward-weighted regression, RWR; Peters & Schaal
2007):

    mu    = (sum_n R_n sum_t phi_tn phi_tn^T)^-1 (sum_n R_n sum_t a_tn phi_tn),
    sigma^2 = (sum_n R_n)^-1 sum_n R_n (1/T) sum_t (a_tn - mu^T phi_tn)^2.

Sample reuse (§8.2). Episodes of the past policies ``pi_l`` enter with the importance weight
of the current policy ``pi_L`` against ``pi_l``. The per-decision form (PIW, §8.2.2)
splits ``R(h) = sum_t gamma^(t-1) r_t`` and gives the product ``gamma^(t-1) r_t phi_t'``
the weight ``w_max(t, t')`` of the steps it depends on; the adaptive form (AIW, §8.2.3)
flattens it to ``w^nu``. Summing over ``t`` first, every step ``(n, t')`` gets the
coefficient

    c_nt' = w_t'^nu sum_{t <= t'} g_t + sum_{t > t'} g_t w_t^nu,     g_t = gamma^(t-1) r_t,

and the update is the weighted least-squares fit with weights ``c`` (:func:`aiw_coefficients`,
:func:`rwr_update`). ``nu = 0`` is NIW (``c_nt' = R_n``, the plain RWR formulas on all data)
and ``nu = 1`` PIW. The book's deviation update divides by ``sum_n sum_t g_t w_t^nu`` (not by
``(1/T) sum c``); we follow it. The episodic weights (EIW, §8.2.1) are available as
``scheme="episodic"``: ``c_nt' = R_n w_Tn``.

Choosing ``nu`` (§8.2.4). ``K``-fold importance-weighted CV: every batch is split into ``K``
folds of whole episodes; ``theta_k(nu)`` is fitted by AIW on the other folds and scored on
fold ``k`` by the per-decision estimate of its expected return. The book writes that
estimate's weight as ``w_t^(L, l)``, the current policy's against the behaviour's, which
does not depend on ``nu``; we use, as Hachiya, Peters & Sugiyama (2011) do, the weight of
the candidate ``theta_k(nu)`` against the behaviour policy, and the self-normalised
``eta = sum_h w_t(h)`` per step (the "more stable variant"; ``normalize=False`` gives
``eta = |fold|``). RRR (§8.2.5) chooses ``nu`` this way at every iteration
(:func:`choose_nu`, :func:`rwr`).

Returns must be non-negative (the lower bound needs ``R >= 0``): every function here raises a
``ValueError`` naming the first negative reward rather than shifting rewards silently;
transform the reward (e.g. ``exp``) before. A task made of independent subsystems, each with
its own policy, state and reward (the book's ball balancing, §8.3), is run with
:class:`IndependentPolicies`; each subsystem is updated (and chooses its ``nu``) on its own.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from statrl_drake import importance as _iw
from statrl_drake.data import Episodes
from statrl_drake.policies import GaussianLinearPolicy, IndependentPolicies
from statrl_drake.search.common import (
    SearchCallback,
    SearchHistory,
    SearchResult,
    SearchStep,
    check_loop_args,
    check_reuse,
)
from statrl_drake.value.model_selection import episode_folds
from statrl_drake.value.solvers import IllConditionedWarning, guarded_solve

__all__ = [
    "NU_GRID",
    "RWR_SCHEMES",
    "IndependentPolicies",
    "RWRUpdate",
    "aiw_coefficients",
    "choose_nu",
    "iwcv_score",
    "rwr",
    "rwr_update",
]

NU_GRID: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)
"""The candidates of the flattening parameter in the book's experiment (§8.3)."""

RWR_SCHEMES = ("adaptive", "episodic")
"""Weights of reused samples: AIW (``nu`` in [0, 1]; NIW and PIW at the ends) or EIW."""

SIGMA_FLOOR = 1e-6
"""A fitted deviation below this (a degenerate fit) is raised to it, with a warning."""


# ------------------------------------------------------------------ the math
def _check_rewards(rewards: np.ndarray) -> None:
    if not np.all(np.isfinite(rewards)):
        raise ValueError("rewards contain NaN or inf")
    if np.any(rewards < 0):
        index = tuple(int(i) for i in np.argwhere(rewards < 0)[0])
        raise ValueError(
            f"RWR needs non-negative rewards (its EM bound assumes R(h) >= 0, §8.1); reward "
            f"{rewards[index]:.4g} at (episode, step) {index} is negative: transform the reward"
            " (e.g. exp(r) or r - min r) before learning"
        )


def aiw_coefficients(
    rewards,
    gamma: float,
    log_weights=None,
    nu: float = 1.0,
    scheme: str = "adaptive",
) -> tuple[np.ndarray, np.ndarray]:
    """The per-step regression weights ``c (N, T)`` and deviation normalisers ``d (N,)``.

    ``c_nt'`` is the module docstring's coefficient of step ``t'`` (``sum_t g_t
    w_max(t,t')^nu``), ``d_n = sum_t g_t w_t^nu`` the episode's share of the book's
    deviation denominator. Both are scaled by a common factor ``exp(-m)`` (``m`` the
    largest flattened log-weight), which the update's ratios do not see.

    Parameters
    ----------
    rewards : array_like, shape (N, T)
        Non-negative rewards ``r_tn``.
    gamma : float
    log_weights : array_like, shape (N, T), optional
        Per-decision log-weights ``log w_t`` (:func:`statrl_drake.importance.
        log_per_decision_weights`); ``None`` means all weights 1 (on-policy, or NIW).
    nu : float
        Flattening in [0, 1] (``scheme="adaptive"``).
    scheme : {"adaptive", "episodic"}
        ``"episodic"`` uses the whole-episode weight ``w_T`` for every product (EIW).
    """
    r = np.asarray(rewards, dtype=float)
    if r.ndim != 2:
        raise ValueError(f"rewards has shape {r.shape}, expected (N, T)")
    _check_rewards(r)
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    if scheme not in RWR_SCHEMES:
        raise ValueError(f"scheme must be one of {RWR_SCHEMES}, got {scheme!r}")
    n, t = r.shape
    g = r * gamma ** np.arange(t)
    if log_weights is None:
        lw = np.zeros((n, t))
    else:
        lw = _iw.check_log_weights(log_weights, "log_weights")
        if lw.shape != (n, t):
            raise ValueError(f"log_weights has shape {lw.shape}, expected {(n, t)} like rewards")
    if scheme == "episodic":
        if nu != 1.0:
            raise ValueError(f"nu is the flattening of scheme 'adaptive'; got nu={nu}")
        lw = np.repeat(lw[:, -1:], t, axis=1)
    else:
        lw = _iw.flatten(lw, nu)
    top = float(np.max(lw)) if lw.size else 0.0
    if top == -np.inf:
        raise ValueError("every importance weight is zero: nothing to fit on")
    w = np.exp(lw - top)
    before = np.cumsum(g, axis=1)  # sum_{t <= t'} g_t
    gw = g * w
    after = np.cumsum(gw[:, ::-1], axis=1)[:, ::-1] - gw  # sum_{t > t'} g_t w_t
    c = w * before + after
    d = np.sum(gw, axis=1)
    return c, d


@dataclass(frozen=True)
class RWRUpdate:
    """One fitted update: ``mu (B, da)``, ``sigma``, and the solve's ridge (0 if none)."""

    mu: np.ndarray
    sigma: float
    ridge: float

    @property
    def params(self) -> np.ndarray:
        return np.append(self.mu.ravel(), self.sigma)


def rwr_update(
    episodes: Episodes,
    policy: GaussianLinearPolicy,
    gamma: float,
    log_weights=None,
    nu: float = 1.0,
    scheme: str = "adaptive",
    ridge: float = 0.0,
) -> RWRUpdate:
    """The (AIW/EIW/NIW) RWR maximiser of the EM bound, §8.1-8.2.3.

    Parameters
    ----------
    episodes : Episodes
        ``N`` episodes (any mix of behaviour policies) of the subsystem.
    policy : GaussianLinearPolicy
        Gives the features ``phi`` (its parameters are not used).
    gamma, log_weights, nu, scheme
        As :func:`aiw_coefficients`; ``log_weights=None`` is the on-policy RWR update (and,
        on reused data, NIW).
    ridge : float
        Relative ridge ``lambda >= 0``: ``lambda * tr(G) / B`` is added to the diagonal of the
        weighted Gram matrix ``G`` (``B`` features) before the solve. ``0`` (default) is the
        book's unregularised maximiser. A kernel that the data barely reach has a tiny
        diagonal entry, and its mean, fitted from a few samples, can come out at tens of
        radians while the Gram matrix stays within the solver's conditioning limit; a
        ridge shrinks such means toward 0 (a prior on ``mu``, outside the book).

    Returns
    -------
    RWRUpdate
        ``mu = (sum c phi phi^T)^-1 sum c a phi`` and
        ``sigma^2 = sum c ||a - mu^T phi||^2 / (T da sum d)``. The linear solve is
        regularised (and warns with :class:`~statrl_drake.value.solvers.
        IllConditionedWarning`) when the weighted Gram matrix is ill-conditioned, e.g. when
        no state falls near some kernel centre.
    """
    if not isinstance(episodes, Episodes):
        raise TypeError(f"episodes must be an Episodes batch, got {type(episodes).__name__}")
    if not isinstance(policy, GaussianLinearPolicy):
        raise TypeError(f"policy must be a GaussianLinearPolicy, got {type(policy).__name__}")
    c, d = aiw_coefficients(episodes.rewards, gamma, log_weights, nu, scheme)
    total = float(np.sum(d))
    if not total > 0:
        raise ValueError(
            "the weighted returns sum to 0 (every reward is 0, or carries weight 0): the RWR "
            "update is undefined"
        )
    n, t = episodes.n_episodes, episodes.horizon
    phi = policy.features(episodes.states[:, :-1].reshape(n * t, episodes.state_dim))
    a = np.asarray(episodes.actions, dtype=float).reshape(n * t, -1)
    cw = c.reshape(-1)
    gram = phi.T @ (cw[:, None] * phi)
    rhs = phi.T @ (cw[:, None] * a)
    if not (np.isfinite(ridge) and ridge >= 0):
        raise ValueError(f"ridge must be a non-negative number, got {ridge}")
    added = ridge * float(np.trace(gram)) / max(gram.shape[0], 1)
    if added > 0:
        gram = gram + added * np.eye(gram.shape[0])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IllConditionedWarning)
        mu, info = guarded_solve(gram, rhs, "the RWR weighted Gram matrix")
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=2)
    resid = a - phi @ mu
    var = float(np.sum(cw * np.sum(resid * resid, axis=1)) / (t * a.shape[1] * total))
    sigma = float(np.sqrt(max(var, 0.0)))
    if not sigma >= SIGMA_FLOOR:
        warnings.warn(
            f"the fitted deviation {sigma:.3g} is below {SIGMA_FLOOR}; raised to it",
            RuntimeWarning,
            stacklevel=2,
        )
        sigma = SIGMA_FLOOR
    jitter = info.jitter * max(float(np.trace(np.abs(gram))) / max(gram.shape[0], 1), 0.0)
    return RWRUpdate(mu=mu, sigma=sigma, ridge=float(jitter + added))


def _with_params(policy: GaussianLinearPolicy, params: np.ndarray) -> GaussianLinearPolicy:
    out = copy.deepcopy(policy)
    out.params = params
    return out


def iwcv_score(
    episodes: Episodes, policy: GaussianLinearPolicy, gamma: float, normalize: bool = True
) -> float:
    """Per-decision importance-weighted estimate of ``policy``'s expected return (§8.2.4).

    ``sum_t gamma^(t-1) sum_h r_th w_th / eta_t`` with ``w_th`` the weight of ``policy``
    against the behaviour (``episodes.logp_behavior``) up to step ``t``, and ``eta_t =
    sum_h w_th`` (``normalize=True``) or the number of episodes.
    """
    if episodes.logp_behavior is None:
        raise ValueError("episodes need logp_behavior for importance weighting")
    lw = _iw.log_per_decision_weights(
        _iw.target_log_probs(policy, episodes), episodes.logp_behavior
    )
    g = episodes.rewards * gamma ** np.arange(episodes.horizon)
    top = np.max(lw, axis=0)  # per step: the ratios below are per step
    if np.any(top == -np.inf):
        return 0.0
    w = np.exp(lw - top)
    if normalize:
        return float(np.sum(np.sum(g * w, axis=0) / np.sum(w, axis=0)))
    scale = np.exp(top)
    if not np.all(np.isfinite(scale)):
        raise ValueError("the unnormalised IWCV weights overflow; use normalize=True")
    return float(np.sum(np.sum(g * w, axis=0) * scale) / episodes.n_episodes)


def _fold_of_batches(sizes: Sequence[int], n_folds: int, rng: np.random.Generator) -> np.ndarray:
    """Fold index of every episode: each batch is split into ``K`` folds on its own."""
    return np.concatenate([episode_folds(int(n), n_folds, rng) for n in sizes])


def choose_nu(
    episodes: Episodes,
    batch_sizes: Sequence[int],
    policy: GaussianLinearPolicy,
    gamma: float,
    nus: Sequence[float] = NU_GRID,
    n_folds: int = 5,
    rng: np.random.Generator | None = None,
    normalize: bool = True,
    ridge: float = 0.0,
) -> tuple[float, np.ndarray]:
    """``nu`` by ``K``-fold IWCV (§8.2.4): ``(best nu, scores per nu)``.

    ``episodes`` are all batches so far in order (sizes ``batch_sizes``), with
    ``logp_behavior`` of their own behaviour policies; ``policy`` is the current one (the
    target of the AIW fit); ``ridge`` as :func:`rwr_update`. Ties go to the smaller ``nu``.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    if sum(batch_sizes) != episodes.n_episodes:
        raise ValueError(f"batch_sizes sum to {sum(batch_sizes)}, not {episodes.n_episodes}")
    nus = [float(v) for v in nus]
    if not nus:
        raise ValueError("nus must hold at least one candidate")
    folds = _fold_of_batches(batch_sizes, n_folds, rng)
    k = int(folds.max()) + 1
    log_w = _iw.log_per_decision_weights(
        _iw.target_log_probs(policy, episodes), episodes.logp_behavior
    )
    scores = np.zeros(len(nus))
    with warnings.catch_warnings():
        # Small training folds are often rank-deficient; the guarded solve regularises them.
        warnings.simplefilter("ignore", IllConditionedWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        for i, nu in enumerate(nus):
            for fold in range(k):
                train, held = folds != fold, folds == fold
                try:
                    fit = rwr_update(episodes[train], policy, gamma, log_w[train], nu, ridge=ridge)
                except ValueError:  # no reward in the training folds: this nu cannot fit
                    scores[i] = -np.inf
                    break
                candidate = _with_params(policy, fit.params)
                scores[i] += iwcv_score(episodes[held], candidate, gamma, normalize) / k
    return nus[int(np.argmax(scores))], scores


# -------------------------------------------------------------------- driver
def _subsystems(env, policy, batch: Episodes) -> list[Episodes]:
    if isinstance(policy, IndependentPolicies):
        rewards = getattr(env, "subsystem_rewards", None)
        if rewards is None:
            raise TypeError("IndependentPolicies needs env.subsystem_rewards(episodes)")
        return policy.subsystem_episodes(batch, rewards(batch))
    return [batch.replace(logp_behavior=_iw.target_log_probs(policy, batch))]


def _parts(policy) -> list[GaussianLinearPolicy]:
    parts = policy.policies if isinstance(policy, IndependentPolicies) else [policy]
    for p in parts:
        if not isinstance(p, GaussianLinearPolicy):
            raise TypeError(f"RWR updates GaussianLinearPolicy, got {type(p).__name__}")
    return parts


def _test_return(env, policy, n: int, horizon: int, gamma: float, rng) -> float:
    return float(np.mean(env.rollout(policy, n, horizon, rng).returns(gamma)))


def _check_nu(nu) -> float | str:
    if isinstance(nu, str):
        if nu != "iwcv":
            raise ValueError(f"nu must be a number in [0, 1] or 'iwcv', got {nu!r}")
        return nu
    if not (np.isfinite(nu) and 0.0 <= nu <= 1.0):
        raise ValueError(f"nu must be in [0, 1] or 'iwcv', got {nu}")
    return float(nu)


def rwr(
    env,
    policy,
    *,
    n_iterations: int,
    n_episodes: int,
    horizon: int,
    gamma: float,
    rng: np.random.Generator,
    nu: float | str = "iwcv",
    reuse: None | str | int = "all",
    nus: Sequence[float] = NU_GRID,
    n_folds: int = 5,
    scheme: str = "adaptive",
    ridge: float = 0.0,
    test_episodes: int = 0,
    callback: SearchCallback | None = None,
) -> SearchResult:
    """RWR (§8.1) and its sample-reuse variants NIW, PIW, AIW and RRR (§8.2).

    Each iteration collects ``n_episodes`` episodes with the current policy, fits every
    subsystem's new ``(mu, sigma)`` on the batches of the reuse window with per-decision
    weights of the current policy against each batch's behaviour policy, flattened by
    ``nu``, and replaces the parameters (no step size: the EM maximiser is taken).

    ==================  ===========================================================
    RWR (on-policy)     ``reuse=None`` (each update on its own fresh episodes)
    NIW / PIW / AIW     ``reuse="all"``, ``nu=0`` / ``nu=1`` / ``nu`` in (0, 1)
    RRR                 ``reuse="all"``, ``nu="iwcv"``: chosen from ``nus`` by
                        ``n_folds``-fold IWCV at every iteration (:func:`choose_nu`)
    EIW                 ``scheme="episodic"`` (needs ``nu=1``)
    ==================  ===========================================================

    Parameters
    ----------
    env
        ``rollout(policy, n, T, rng) -> Episodes``; with :class:`IndependentPolicies` also
        ``subsystem_rewards(episodes) -> (K, N, T)`` (each subsystem's own reward).
    policy
        A :class:`~statrl_drake.policies.GaussianLinearPolicy` or an
        :class:`IndependentPolicies` of them; copied, not modified.
    n_iterations, n_episodes, horizon, gamma
        ``K`` updates, ``N`` new episodes each, length ``T``, discount.
    rng : numpy.random.Generator
        Draws everything; test episodes and folds use child generators (``rng.spawn``), so
        turning the test episodes on or off does not change the learning run.
    nu : float or "iwcv"
    reuse : None, "all" or int
        The current batch only, all batches, or the last ``k``.
    ridge : float
        Relative ridge of every fit (:func:`rwr_update`); 0 is the book's update.
    test_episodes : int
        Fresh episodes scoring each policy (``SearchResult.test_returns``).
    callback : callable, optional
        ``callback(step)`` after each update, ``step`` a
        :class:`~statrl_drake.search.common.SearchStep` whose ``current`` is the updated
        policy, ``estimate`` ``None`` (RWR fits, it has no gradient) and ``info`` holds
        ``nu`` (one per subsystem) and ``iwcv_scores``; returning True stops the run.

    Returns
    -------
    SearchResult
        ``returns`` and ``test_returns`` sum the subsystems' returns; ``gradient_norms``
        holds the norm of each update's parameter change (there is no gradient);
        ``max_log_weights`` the largest flattened log-weight of the update;
        ``effective_sample_sizes`` Kish's ESS of the per-episode AIW weights at ``t = T``
        (the smallest over subsystems); ``baselines`` and ``resets`` are 0 (RWR has
        neither). The chosen ``nu`` of every iteration reaches ``callback``.
    """
    k_max, n, horizon = check_loop_args(
        rng=rng, n_iterations=n_iterations, n_episodes=n_episodes, horizon=horizon, gamma=gamma
    )
    nu = _check_nu(nu)
    if scheme not in RWR_SCHEMES:
        raise ValueError(f"scheme must be one of {RWR_SCHEMES}, got {scheme!r}")
    if scheme == "episodic" and nu != 1.0:
        raise ValueError("scheme='episodic' (EIW) has no flattening: use nu=1")
    window = check_reuse(reuse)
    if nu == "iwcv" and n < 2:
        raise ValueError("IWCV needs at least 2 episodes per batch")
    if isinstance(test_episodes, bool) or int(test_episodes) != test_episodes or test_episodes < 0:
        raise ValueError(f"test_episodes must be a non-negative integer, got {test_episodes!r}")

    policy = copy.deepcopy(policy)
    parts = _parts(policy)
    test_rng, fold_rng = rng.spawn(2)
    history: list[list[Episodes]] = []  # per batch, per subsystem
    results = SearchHistory(
        policy.params,
        _test_return(env, policy, test_episodes, horizon, gamma, test_rng)
        if test_episodes
        else None,
    )

    for k in range(k_max):
        batch = env.rollout(policy, n, horizon, rng)
        if batch.n_episodes != n or batch.horizon != horizon:
            raise ValueError(f"env.rollout returned {batch.n_episodes} episodes of "
                             f"T={batch.horizon}, expected {n} of T={horizon}")  # fmt: skip
        subs = _subsystems(env, policy, batch)
        for s in subs:
            _check_rewards(s.rewards)
        history.append(subs)
        if window is not None:
            del history[:-window]
        chosen, top, n_eff = [], -np.inf, np.inf
        scores_all = []
        old = policy.params
        for j, part in enumerate(parts):
            batches = [h[j] for h in history]
            data = Episodes.concatenate(batches) if len(batches) > 1 else batches[0]
            if len(batches) == 1:
                log_w = np.zeros((data.n_episodes, horizon))  # on-policy: weights 1
            else:
                log_w = _iw.log_per_decision_weights(
                    _iw.target_log_probs(part, data), data.logp_behavior
                )
            if nu == "iwcv":
                nu_j, scores = choose_nu(data, [b.n_episodes for b in batches], part, gamma,
                                         nus, n_folds, fold_rng, ridge=ridge)  # fmt: skip
                scores_all.append(scores.tolist())
            else:
                nu_j = nu
            fit = rwr_update(data, part, gamma, log_w, nu_j, scheme, ridge)
            part.params = fit.params
            chosen.append(nu_j)
            flat = log_w[:, -1] if scheme == "episodic" else _iw.flatten(log_w[:, -1], nu_j)
            top = max(top, float(np.max(flat)))
            n_eff = min(n_eff, _iw.effective_sample_size(flat))
        tested = None
        if test_episodes:
            tested = _test_return(env, policy, test_episodes, horizon, gamma, test_rng)
        results.add(policy.params, float(np.mean(batch.returns(gamma))),
                    float(np.linalg.norm(policy.params - old)), max_log_weight=top,
                    effective_sample_size=n_eff, n_samples=sum(h[0].n_episodes for h in history),
                    test_return=tested)  # fmt: skip
        if callback is not None:
            info = {"nu": chosen, "iwcv_scores": scores_all}
            if callback(SearchStep(k, policy, None, tested, info)):
                break

    return results.result()
