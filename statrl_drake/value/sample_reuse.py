"""Sample-reuse policy iteration (SRPI) with adaptive importance weighting, book ch. 4.

Policy evaluation reuses every episode collected so far, whatever policy collected it,
by weighting the squared Bellman residual of step ``t`` of episode ``n`` with the flattened
per-decision importance weight of the evaluated policy ``pi`` over that episode's
behaviour policy (AIW, §4.2.3, and its many-policy form eq. 4.3):

    theta_AIW = (Psi^T W^nu Psi)^-1 Psi^T W^nu r,   W = diag(prod_{t'<=t} pi / pi_l).

``nu = 0`` is plain LSPI on the pooled data (NIW), ``nu = 1`` the consistent but noisy
per-decision weighting (PIW). The flattening is chosen by importance-weighted
cross-validation (IWCV, §4.3.1): ``K`` folds of whole episodes; for each candidate ``nu``
fit on ``K - 1`` folds and score the held-out fold by its per-decision weighted
(``nu = 1``) squared residual, ::

    G_IWCV = (1/K) sum_k (1/|rows of fold k|) sum_{rows of fold k} w_t (theta_k^T psi-hat - r)^2,

whose expectation is the generalisation error (4.1) of a fit on ``(K-1)/K`` of the data:
only the held-out weights are unflattened, so the estimate stays unbiased whatever ``nu``
the fit used (Sugiyama, Krauledat & Mueller 2007). With ``N`` divisible by ``K`` the per-fold
mean is the book's ``K / (NT)`` normalisation.

SRPI (§4.4) alternates: collect ``N`` episodes with the current policy ``pi_L``, choose
``nu_L`` by IWCV on all ``L`` rounds' episodes, evaluate ``pi_L`` with AIW at ``nu_L``, improve
(Gibbs, eq. 4.4, or epsilon-greedy).

Choices where the book is terse, following Hachiya et al. (2009), "Adaptive importance
sampling for value function approximation in off-policy reinforcement learning":

- ``psi-hat`` takes the next-state expectation under the *evaluated* policy,
  ``E_{pi(a'|s')}[phi(s', a')]`` (the book's §4.1 prints the sampling policy there; the
  Bellman equation of ``Q^pi`` needs ``pi``), averaged without weights over the samples that
  share ``(s, a)`` (§2.2.2): the transition density does not depend on the policy.
- In IWCV each fold's ``psi-hat`` is built from that fold alone (training folds pool among
  themselves), as in :mod:`statrl_drake.value.model_selection`.
- The default grid is the book's ``nu in {0, 0.1, ..., 1}`` (§4.3.2); ties go to the
  smallest ``nu``.

Speed. :class:`ReuseStore` evaluates the state features of every stored episode once, when
it is added; each round recomputes only what depends on the evaluated policy (its action
probabilities at the stored states, ``psi-hat`` and the weights). IWCV forms the weighted
Gram matrix of each fold once per ``nu`` and gets each training set's by summing the other
folds' (continuous states, where no ``(s, a)`` repeats and ``psi-hat`` does not depend on
the split); weights are exponentiated relative to each fold's largest log-weight, so no
horizon overflows them.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.special import logsumexp

from statrl_drake import importance as iw
from statrl_drake.data import Episodes
from statrl_drake.features.base import StateActionCopy
from statrl_drake.policies import DiscretePolicy, GibbsPolicy
from statrl_drake.value import solvers
from statrl_drake.value.lspi import ESTIMATORS, improve
from statrl_drake.value.model_selection import episode_folds
from statrl_drake.value.solvers import IllConditionedWarning

__all__ = [
    "NU_GRID",
    "IWCVResult",
    "ReuseStore",
    "SRPIResult",
    "generalization_error",
    "importance_weighted_cv",
    "srpi",
]

NU_GRID: tuple[float, ...] = tuple(round(0.1 * i, 1) for i in range(11))
"""The book's candidate flattening parameters, ``0, 0.1, ..., 1`` (§4.3.2)."""


@dataclass(frozen=True)
class IWCVResult:
    """IWCV over a grid of flattening parameters (§4.3.1).

    ``scores[i]`` is ``G_IWCV`` of ``nus[i]`` (``inf`` if it overflows a float; ``log_scores``
    is always finite or ``-inf``), ``best_nu`` its minimiser, ``thetas[i]`` the AIW fit of
    ``nus[i]`` on all the data and ``theta`` the one of ``best_nu``.
    """

    nus: np.ndarray
    scores: np.ndarray
    log_scores: np.ndarray
    best_nu: float
    thetas: np.ndarray

    @property
    def theta(self) -> np.ndarray:
        return self.thetas[int(np.flatnonzero(self.nus == self.best_nu)[0])]


@dataclass(frozen=True)
class Evaluation:
    """What one evaluated policy needs from the stored rows (episode-major)."""

    next_term: np.ndarray  # E_pi[phi(s', a')] per row, before pooling (rows, B)
    log_w: np.ndarray  # per-decision log-weights per row (rows,)


def flat_log_weights(log_w: np.ndarray, nu: float) -> np.ndarray:
    """The flattened log-weights ``nu log w`` of adaptive importance weighting (eq. 4.3),
    with ``nu = 0`` giving 0 even for a weight of 0 (``0^0 = 1``)."""
    return np.zeros_like(log_w) if _check_nu(nu) == 0.0 else nu * log_w


def _check_nu(nu: float) -> float:
    if not (np.isfinite(nu) and 0.0 <= nu <= 1.0):
        raise ValueError(f"nu must be in [0, 1], got {nu}")
    return float(nu)


class ReuseStore:
    """Every episode collected so far, with its features evaluated once.

    Rows are episode-major (row ``n T + t`` is step ``t`` of stored episode ``n``). Batches
    are appended with :meth:`add`; nothing computed for a stored batch is recomputed when a
    later one arrives.

    Parameters
    ----------
    features:
        ``phi(s, a)``: state features copied over the actions (eq. 3.1).
    pool_same_state_action:
        Average ``psi-hat``'s next-state term over the samples that share ``(s, a)``
        (§2.2.2). It only matters where states repeat (tabular tasks).
    """

    def __init__(self, features: StateActionCopy, pool_same_state_action: bool = True) -> None:
        if not isinstance(features, StateActionCopy):
            raise TypeError("features must be a StateActionCopy (state features x action set)")
        self.features = features
        self.pool_same_state_action = bool(pool_same_state_action)
        self._batches: list[dict] = []
        self._cache: dict | None = None

    # ------------------------------------------------------------------ data
    def add(self, episodes: Episodes) -> None:
        """Append a batch: its state features are evaluated here, once."""
        if not episodes.discrete or episodes.n_actions != self.features.n_actions:
            raise ValueError(
                f"episodes must have {self.features.n_actions} discrete actions, got "
                f"n_actions={episodes.n_actions}"
            )
        if episodes.logp_behavior is None:
            raise ValueError(
                "episodes.logp_behavior is missing: importance weighting needs the behaviour "
                "policy's log-probability of every taken action"
            )
        if self._batches and (
            episodes.horizon != self.horizon or episodes.state_dim != self._batches[0]["ds"]
        ):
            raise ValueError(
                f"batch has T={episodes.horizon}, ds={episodes.state_dim}; the store holds "
                f"T={self.horizon}, ds={self._batches[0]['ds']}"
            )
        n, t, ds = episodes.n_episodes, episodes.horizon, episodes.state_dim
        phi_all = np.asarray(
            self.features.state_features(episodes.states.reshape(n * (t + 1), ds)), dtype=float
        ).reshape(n, t + 1, -1)
        p = phi_all.shape[2]
        actions = episodes.actions[:, :, 0].reshape(n * t)
        phi_s = phi_all[:, :-1].reshape(n * t, p)
        self._batches.append(
            {
                "ds": ds,
                "n": n,
                "T": t,
                "states": episodes.states[:, :-1].reshape(n * t, ds),
                "next_states": episodes.states[:, 1:].reshape(n * t, ds),
                "actions": actions,
                "rewards": episodes.rewards.reshape(n * t),
                "logp_behavior": np.asarray(episodes.logp_behavior, dtype=float),
                "phi_s": phi_s,
                "phi_next": phi_all[:, 1:].reshape(n * t, p),
                "phi": self.features.from_state_features(phi_s, actions),
            }
        )
        self._cache = None

    @property
    def n_batches(self) -> int:
        return len(self._batches)

    @property
    def n_episodes(self) -> int:
        return sum(b["n"] for b in self._batches)

    @property
    def horizon(self) -> int:
        if not self._batches:
            raise ValueError("the store is empty")
        return self._batches[0]["T"]

    @property
    def n_rows(self) -> int:
        return self.n_episodes * self.horizon if self._batches else 0

    def data(self) -> dict:
        """The batches concatenated (cached until the next :meth:`add`)."""
        if not self._batches:
            raise ValueError("the store is empty: add episodes first")
        if self._cache is None:
            keys = [k for k in self._batches[0] if k not in ("ds", "n", "T")]
            cat = {k: np.concatenate([b[k] for b in self._batches]) for k in keys}
            cat["episode"] = np.repeat(np.arange(self.n_episodes), self.horizon)
            cat["groups"] = self._groups(cat["states"], cat["actions"])
            self._cache = cat
        return self._cache

    def _groups(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray | None:
        """Group index of each row's ``(s, a)`` if some repeat (else ``None``: no pooling)."""
        if not self.pool_same_state_action:
            return None
        first = np.sort(states[:, 0])
        if first.size < 2 or np.all(first[1:] != first[:-1]):
            return None
        keys = np.column_stack([states, actions.astype(float)])
        _, inverse = np.unique(keys, axis=0, return_inverse=True)
        return inverse.reshape(-1)

    # ------------------------------------------------------------ evaluation
    def _shares_features(self, policy: DiscretePolicy) -> bool:
        pf = getattr(policy, "features", None)
        return pf is not None and pf.state_features is self.features.state_features

    def evaluate(self, policy: DiscretePolicy) -> Evaluation:
        """``E_pi[phi(s', .)]`` and the per-decision log-weights of ``policy``."""
        d = self.data()
        m = self.features.n_actions
        if self._shares_features(policy):
            probs = policy.probabilities_from_state_features(d["phi_next"])
            logp_all = policy.log_probabilities_from_state_features(d["phi_s"])
            logp = logp_all[np.arange(logp_all.shape[0]), d["actions"]]
        else:
            probs = policy.probabilities(d["next_states"])
            logp = np.asarray(policy.log_prob(d["states"], d["actions"]), dtype=float)
        if probs.shape[1] != m:
            raise ValueError(f"policy has {probs.shape[1]} actions, features were built for {m}")
        phi_next = d["phi_next"]
        next_term = self.features.mix_over_actions(phi_next, probs)
        n, t = self.n_episodes, self.horizon
        log_w = iw.log_per_decision_weights(logp.reshape(n, t), d["logp_behavior"])
        return Evaluation(next_term, log_w.reshape(-1))

    def psi(self, ev: Evaluation, gamma: float, rows: np.ndarray | None = None) -> np.ndarray:
        """``psi-hat`` of the given rows, pooled among those rows only."""
        d = self.data()
        phi = d["phi"] if rows is None else d["phi"][rows]
        term = ev.next_term if rows is None else ev.next_term[rows]
        groups = d["groups"]
        if groups is not None:
            g = groups if rows is None else groups[rows]
            sums = np.zeros((int(groups.max()) + 1, term.shape[1]))
            np.add.at(sums, g, term)
            counts = np.bincount(g, minlength=sums.shape[0])
            term = sums[g] / counts[g][:, None]
        return phi - gamma * term

    def fit(
        self,
        policy: DiscretePolicy,
        gamma: float,
        nu: float,
        estimator: str = "bellman_residual",
        regularizer: str = "none",
        lam: float = 0.0,
    ) -> np.ndarray:
        """``theta-hat_AIW`` of ``policy`` at flattening ``nu`` on every stored episode (eq. 4.3).

        The same estimate as :func:`~statrl_drake.value.lspi.fit_q` with
        ``importance="adaptive"`` on the concatenated episodes, without recomputing features.
        """
        nu = _check_nu(nu)
        _check_options(estimator, regularizer, lam, gamma)
        d = self.data()
        ev = self.evaluate(policy)
        psi = self.psi(ev, gamma)
        stats = _block_stats(d["phi"], psi, d["rewards"], flat_log_weights(ev.log_w, nu), estimator)
        return _solve(_normalized(stats), estimator, regularizer, lam, check=True)

    def iwcv(
        self,
        policy: DiscretePolicy,
        gamma: float,
        nus: Sequence[float] = NU_GRID,
        n_folds: int = 5,
        rng: np.random.Generator | None = None,
        estimator: str = "bellman_residual",
        regularizer: str = "none",
        lam: float = 0.0,
        folds: np.ndarray | None = None,
    ) -> IWCVResult:
        """Choose the flattening ``nu`` of ``policy``'s evaluation by K-fold IWCV (§4.3.1).

        ``folds`` (a fold index per stored episode) overrides the random split drawn from
        ``rng`` (default ``np.random.default_rng(0)``).
        """
        nus = np.array([_check_nu(v) for v in nus], dtype=float)
        if nus.size == 0:
            raise ValueError("nus must hold at least one candidate")
        _check_options(estimator, regularizer, lam, gamma)
        d = self.data()
        if folds is None:
            rng = np.random.default_rng(0) if rng is None else rng
            folds = episode_folds(self.n_episodes, n_folds, rng)
        folds = np.asarray(folds)
        if folds.shape != (self.n_episodes,):
            raise ValueError(f"folds has shape {folds.shape}, expected ({self.n_episodes},)")
        k = int(folds.max()) + 1
        if k < 2 or np.any(np.bincount(folds, minlength=k) == 0):
            raise ValueError("folds must label the episodes 0..K-1 with K >= 2, none empty")
        ev = self.evaluate(policy)
        row_fold = np.repeat(folds, self.horizon)
        order = np.argsort(row_fold, kind="stable")
        bounds = np.searchsorted(row_fold[order], np.arange(k + 1))
        blocks = [order[bounds[j] : bounds[j + 1]] for j in range(k)]
        slices = [slice(bounds[j], bounds[j + 1]) for j in range(k)]
        # Rows sorted by fold once, so every fold is a contiguous slice below.
        phi = d["phi"][order] if estimator == "fixed_point" else None
        rewards = d["rewards"][order]
        log_w = ev.log_w[order]
        all_psi = self.psi(ev, gamma)
        if d["groups"] is None:
            fold_psi = all_psi[order]
            train_psi = None
        else:
            fold_psi = np.concatenate([self.psi(ev, gamma, rows) for rows in blocks])
            train_psi = [
                self.psi(ev, gamma, np.concatenate(blocks[:j] + blocks[j + 1 :])) for j in range(k)
            ]
        log_scores = np.empty(nus.size)
        thetas = np.empty((nus.size, self.features.n_features))
        with warnings.catch_warnings():
            # Small training folds are often rank-deficient; the guarded solver regularises.
            warnings.simplefilter("ignore", IllConditionedWarning)
            for i, nu in enumerate(nus):
                lw = flat_log_weights(log_w, nu)
                if train_psi is None:
                    stats = _fold_stats(phi, fold_psi, rewards, lw, slices, estimator)
                    trains = [_combine(stats[:j] + stats[j + 1 :]) for j in range(k)]
                    total = _combine(stats)
                else:
                    trains = []
                    for j in range(k):
                        keep = np.ones(rewards.size, dtype=bool)
                        keep[slices[j]] = False
                        trains.append(
                            _block_stats(
                                None if phi is None else phi[keep],
                                train_psi[j],
                                rewards[keep],
                                lw[keep],
                                estimator,
                            )
                        )
                    total = _block_stats(
                        d["phi"], all_psi, d["rewards"], flat_log_weights(ev.log_w, nu), estimator
                    )
                fold_scores = []
                for j, sl in enumerate(slices):
                    theta = _solve(_normalized(trains[j]), estimator, regularizer, lam)
                    resid = fold_psi[sl] @ theta - rewards[sl]
                    with np.errstate(divide="ignore"):
                        terms = log_w[sl] + 2.0 * np.log(np.abs(resid))
                    fold_scores.append(logsumexp(terms) - np.log(resid.size))
                log_scores[i] = logsumexp(fold_scores) - np.log(k)
                thetas[i] = _solve(_normalized(total), estimator, regularizer, lam)
        with np.errstate(over="ignore"):
            scores = np.exp(log_scores)
        best = float(nus[int(np.argmin(log_scores))])
        return IWCVResult(nus, scores, log_scores, best, thetas)


# ---------------------------------------------------------------- solving
@dataclass(frozen=True)
class _Stats:
    """Weighted sufficient statistics of a block of rows, weights ``exp(lw - c)``."""

    matrix: np.ndarray  # Psi^T W Psi (Bellman residual) or Phi^T W Psi (fixed point)
    vector: np.ndarray  # Psi^T W r or Phi^T W r
    weight_sum: float  # sum of the scaled weights
    n: int  # rows
    c: float  # the weights' scale: true weight = scaled weight * exp(c)


def _block_stats(
    phi: np.ndarray | None, psi: np.ndarray, rewards: np.ndarray, lw: np.ndarray, estimator: str
) -> _Stats:
    """Statistics of rows with log-weights ``lw``, scaled by the block's largest weight
    (``phi`` is only read by the fixed-point estimator)."""
    return _fold_stats(phi, psi, rewards, lw, [slice(0, rewards.size)], estimator)[0]


def _fold_stats(
    phi: np.ndarray | None,
    psi: np.ndarray,
    rewards: np.ndarray,
    lw: np.ndarray,
    slices: Sequence[slice],
    estimator: str,
) -> list[_Stats]:
    """:func:`_block_stats` of each contiguous slice of rows, the weights scaled per slice."""
    if np.all(lw == 0.0):
        scale = None  # NIW: plain products, no scaling at all
    else:
        c = np.empty(rewards.size)
        for sl in slices:
            top = np.max(lw[sl]) if sl.stop > sl.start else 0.0
            if top == -np.inf:
                raise ValueError("every importance weight of a fold of rows is 0")
            c[sl] = top
        scale = np.exp(0.5 * (lw - c))
    y = psi if scale is None else psi * scale[:, None]
    ry = rewards if scale is None else rewards * scale
    x = None
    if estimator == "fixed_point":
        x = phi if scale is None else phi * scale[:, None]
    out = []
    for sl in slices:
        ys, rs = y[sl], ry[sl]
        xs = ys if x is None else x[sl]
        n = sl.stop - sl.start
        top = 0.0 if scale is None or n == 0 else float(np.max(lw[sl]))
        weight_sum = float(n if scale is None else np.dot(scale[sl], scale[sl]))
        out.append(_Stats(xs.T @ ys, xs.T @ rs, weight_sum, n, top))
    return out


def _combine(parts: Sequence[_Stats]) -> _Stats:
    """Statistics of the union of blocks, rescaled to the largest of their scales."""
    c = max(p.c for p in parts)
    f = [np.exp(p.c - c) for p in parts]
    return _Stats(
        sum(fi * p.matrix for fi, p in zip(f, parts, strict=True)),
        sum(fi * p.vector for fi, p in zip(f, parts, strict=True)),
        float(sum(fi * p.weight_sum for fi, p in zip(f, parts, strict=True))),
        sum(p.n for p in parts),
        c,
    )


def _normalized(stats: _Stats) -> _Stats:
    """The statistics with the weights scaled to mean 1 over the rows (as ``fit_q`` does)."""
    scale = stats.n / stats.weight_sum
    return _Stats(stats.matrix * scale, stats.vector * scale, float(stats.n), stats.n, 0.0)


def _solve(stats: _Stats, estimator: str, regularizer: str, lam: float, check=False):
    lam_eff = 0.0 if regularizer == "none" else float(lam)
    if estimator == "bellman_residual":
        theta, _ = solvers.ridge(
            stats.matrix, stats.vector, stats.n, lam_eff, name="Psi^T W Psi (AIW, §4.2.3)"
        )
    else:
        b = stats.matrix.shape[0]
        theta, _ = solvers.guarded_solve(
            stats.matrix / stats.n + lam_eff * np.eye(b),
            stats.vector / stats.n,
            name="Phi^T W Psi (AIW fixed point)",
        )
    if check and not np.all(np.isfinite(theta)):
        raise FloatingPointError("policy evaluation produced a non-finite theta")
    return theta


def _check_options(estimator: str, regularizer: str, lam: float, gamma: float) -> None:
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")
    if regularizer not in ("none", "ridge"):
        raise ValueError(f"regularizer must be 'none' or 'ridge' here, got {regularizer!r}")
    if not (np.isfinite(lam) and lam >= 0):
        raise ValueError(f"lam must be a finite number >= 0, got {lam}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")


def importance_weighted_cv(
    episodes: Episodes,
    features: StateActionCopy,
    policy: DiscretePolicy,
    gamma: float,
    nus: Sequence[float] = NU_GRID,
    n_folds: int = 5,
    rng: np.random.Generator | None = None,
    estimator: str = "bellman_residual",
    pool_same_state_action: bool = True,
) -> IWCVResult:
    """IWCV of the flattening parameter on one batch of off-policy episodes (§4.3.1).

    ``episodes`` carry their behaviour log-probabilities; ``policy`` is the one evaluated.
    See :meth:`ReuseStore.iwcv`.
    """
    store = ReuseStore(features, pool_same_state_action)
    store.add(episodes)
    return store.iwcv(policy, gamma, nus, n_folds, rng, estimator)


# ---------------------------------------------------------------- ground truth
def generalization_error(mdp, features: StateActionCopy, policy, theta, horizon: int) -> float:
    """The true generalisation error G of eq. (4.1) on a finite MDP, exactly.

    ``G(theta) = (1/T) sum_{t=1}^T E_{p^pi}[(theta^T psi(s_t, a_t) - r(s_t, a_t))^2]`` with
    the exact ``psi(s, a) = phi(s, a) - gamma sum_s' p(s'|s,a) sum_a' pi(a'|s') phi(s', a')``,
    the expected reward ``r(s, a)`` and the state-action distribution of step ``t`` of
    ``pi`` from the initial distribution. ``mdp`` is any object with ``transitions``
    ``(S, A, S)``, ``expected_reward()``, ``initial``, ``gamma``, ``state_labels`` and
    ``policy_table(policy)`` (a :class:`~statrl_drake.envs.TabularMDP`); ``policy`` may be a
    policy or an ``(S, A)`` table.
    """
    psi, occupancy = exact_psi(mdp, features, policy, horizon)
    resid = psi @ np.asarray(theta, dtype=float) - mdp.expected_reward()
    return float(np.sum(occupancy * resid**2) / int(horizon))


def exact_psi(mdp, features: StateActionCopy, policy, horizon: int) -> tuple:
    """The exact ``psi (S, A, B)`` of :func:`generalization_error` on a finite MDP and the
    summed occupancy ``(S, A)`` of ``pi``'s steps ``1..T`` from the initial distribution
    (divide by ``T`` for the average state-action distribution)."""
    horizon = int(horizon)
    if horizon < 1:
        raise ValueError(f"horizon must be >= 1, got {horizon}")
    table = mdp.policy_table(policy)
    phi = features.all_actions(np.asarray(mdp.state_labels, dtype=float)[:, None])  # (S, A, B)
    p = np.asarray(mdp.transitions)
    expected_next = np.einsum("sa,sab->sb", table, phi)
    psi = phi - mdp.gamma * np.einsum("sak,kb->sab", p, expected_next)
    p_pi = np.einsum("sa,sak->sk", table, p)
    d = np.asarray(mdp.initial, dtype=float)
    occupancy = np.zeros_like(table)
    for _ in range(horizon):
        occupancy += d[:, None] * table
        d = d @ p_pi
    return psi, occupancy


# ---------------------------------------------------------------- SRPI
@dataclass
class SRPIResult:
    """What :func:`srpi` learned, one entry per round ``L = 1, 2, ...``.

    ``evaluated[L-1]`` is ``pi_L`` (it collected round ``L``'s episodes), ``policies[L-1]``
    the improved ``pi_{L+1}`` learned from all episodes of rounds ``1..L``, ``nus[L-1]`` the
    flattening used and ``cv[L-1]`` its IWCV (``None`` for a fixed ``nu``).
    ``train_returns[L-1]`` is the mean discounted return of round ``L``'s episodes.
    """

    theta: np.ndarray
    policy: DiscretePolicy
    thetas: list[np.ndarray] = field(default_factory=list)
    policies: list[DiscretePolicy] = field(default_factory=list)
    evaluated: list[DiscretePolicy] = field(default_factory=list)
    nus: list[float] = field(default_factory=list)
    cv: list[IWCVResult | None] = field(default_factory=list)
    train_returns: list[float] = field(default_factory=list)
    store: ReuseStore | None = None


def _schedule(value: float | Callable[[int], float], iteration: int) -> float:
    return float(value(iteration) if callable(value) else value)


def srpi(
    features: StateActionCopy,
    gamma: float,
    collect: Callable[[DiscretePolicy, int], Episodes],
    n_iterations: int,
    *,
    nu: float | str = "iwcv",
    nus: Sequence[float] = NU_GRID,
    n_folds: int = 5,
    rule: str = "gibbs",
    tau: float | Callable[[int], float] = 1.0,
    epsilon: float | Callable[[int], float] = 0.1,
    estimator: str = "bellman_residual",
    regularizer: str = "none",
    lam: float = 0.0,
    initial_policy: DiscretePolicy | None = None,
    rng: np.random.Generator | None = None,
    pool_same_state_action: bool = True,
) -> SRPIResult:
    """Sample-reuse policy iteration (§4.4.1).

    Round ``L = 1 .. n_iterations``: ``collect(pi_L, L)`` returns new episodes of the current
    policy (with ``logp_behavior``; the same protocol as
    :func:`~statrl_drake.value.iteration.policy_iteration`'s ``collect``); ``pi_L`` is evaluated
    on the episodes of all rounds so far by AIW (eq. 4.3), with ``nu_L`` chosen by ``K``-fold
    IWCV over ``nus`` (``nu="iwcv"``, the book's SRPI) or fixed (``nu=0``: NIW, all samples
    pooled without weights; ``nu=1``: PIW); then improved by ``rule`` (``"gibbs"``, eq. 4.4,
    with temperature ``tau``, or ``"epsilon"``), either may be a callable of ``L`` (the book:
    ``tau = 2L`` on the chain walk, ``tau = L`` on the pendulum and mountain car).

    ``initial_policy`` defaults to uniformly random actions; ``rng`` draws the IWCV folds
    (a new split of all stored episodes every round).
    """
    if n_iterations < 1:
        raise ValueError(f"n_iterations must be >= 1, got {n_iterations}")
    if not (isinstance(nu, str) and nu == "iwcv"):
        if isinstance(nu, str):
            raise ValueError(f"nu must be 'iwcv' or a number in [0, 1], got {nu!r}")
        nu = _check_nu(nu)
    _check_options(estimator, regularizer, lam, gamma)
    rng = np.random.default_rng(0) if rng is None else rng
    policy = initial_policy or GibbsPolicy(features, np.zeros(features.n_features), tau=1.0)
    store = ReuseStore(features, pool_same_state_action)
    result = SRPIResult(np.zeros(features.n_features), policy, store=store)
    for iteration in range(1, n_iterations + 1):
        batch = collect(policy, iteration)
        store.add(batch)
        result.train_returns.append(float(np.mean(batch.returns(gamma))))
        if nu == "iwcv":
            cv = store.iwcv(policy, gamma, nus, n_folds, rng, estimator, regularizer, lam)
            theta, nu_used = cv.theta, cv.best_nu
            if not np.all(np.isfinite(theta)):
                raise FloatingPointError("policy evaluation produced a non-finite theta")
        else:
            cv, nu_used = None, nu
            theta = store.fit(policy, gamma, nu, estimator, regularizer, lam)
        result.evaluated.append(policy)
        policy = improve(
            features,
            theta,
            rule,
            epsilon=_schedule(epsilon, iteration),
            tau=_schedule(tau, iteration),
        )
        result.thetas.append(theta)
        result.policies.append(policy)
        result.nus.append(float(nu_used))
        result.cv.append(cv)
        result.theta, result.policy = theta, policy
    return result
