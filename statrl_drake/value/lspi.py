"""Least-squares policy iteration (LSPI), book ch. 2 (Lagoudakis & Parr 2003).

Policy evaluation fits ``Q(s, a) = theta^T phi(s, a)`` by regressing rewards on the composite
basis ``psi(s, a) = phi(s, a) - gamma E_{pi(a'|s') p(s'|s,a)}[phi(s', a')]`` (§2.2.1):

- ``estimator="bellman_residual"``: eq. (2.2), ``theta = (Psi^T Psi)^-1 Psi^T r``, with
  the empirical ``psi-hat`` of §2.2.2 (next-state expectations averaged over every sample
  that starts from the same ``(s, a)``);
- ``estimator="fixed_point"``: the least-squares fixed-point approximation (LSTD-Q),
  ``theta = (Phi^T Psi)^-1 Phi^T r``, which handles the noise in ``psi-hat`` soundly
  (Bradtke & Barto 1996).

Off-policy evaluation (ch. 4): with ``importance`` the squared residual of each sample is
weighted by the importance weight of the evaluated policy over the behaviour policy that
collected it (``Episodes.logp_behavior``), §4.2: ``"episodic"`` (EIW, eq. 4.2),
``"per_decision"`` (PIW) or ``"adaptive"`` (AIW, the per-decision weight to the power
``nu``). The Bellman-residual fit becomes ``theta = (Psi^T W Psi)^-1 Psi^T W r`` (§4.2.3) and
the fixed-point fit ``theta = (Phi^T W Psi)^-1 Phi^T W r``.

Regularisation (§2.2.3) is ``"none"``, ``"ridge"`` or ``"lasso"`` with strength ``lam`` on the
per-sample objective (see :mod:`statrl_drake.value.solvers` for the 1/NT convention). For the
fixed-point estimator, which is not the minimiser of a loss, ridge adds ``lam I`` to
``Phi^T Psi / NT``, and LASSO minimises the L1-penalised *projected* Bellman residual
``(1/NT)||Pi (Psi theta - r)||^2 + lam ||theta||_1`` with ``Pi`` the projection onto the
span of ``Phi`` (the L1-PBR estimator of Geist & Scherrer 2011), whose unpenalised minimiser
is the LSTD-Q solution.

Policy improvement (§2.1.2) is greedy, epsilon-greedy or Gibbs; the loop driver
:func:`~statrl_drake.value.iteration.policy_iteration` (in its own module, since it uses
model selection, which uses this module) either reuses a fixed batch of episodes (offline
LSPI) or collects new episodes with the current policy each round (on-policy, as in the
book's experiments).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from statrl_drake import importance as iw
from statrl_drake.data import Episodes, Transitions, as_action_indices
from statrl_drake.features.base import StateActionCopy
from statrl_drake.policies import (
    DiscretePolicy,
    EpsilonGreedyPolicy,
    GibbsPolicy,
    GreedyPolicy,
)
from statrl_drake.value import solvers

if TYPE_CHECKING:
    from statrl_drake.value.robust import RobustFit

__all__ = [
    "ESTIMATORS",
    "REGULARIZERS",
    "BellmanDesign",
    "LSPIFit",
    "bellman_design",
    "fit_q",
    "solve_q",
    "improve",
]

ESTIMATORS = ("bellman_residual", "fixed_point")
REGULARIZERS = ("none", "ridge", "lasso")


@dataclass(frozen=True)
class BellmanDesign:
    """The regression problem of one policy evaluation (time-major rows, §2.2.2).

    ``phi (n, B)`` is ``phi(s_t, a_t)``, ``psi (n, B)`` the empirical composite basis,
    ``rewards (n,)``, and ``episode (n,)`` the episode each row came from (for CV folds).
    ``weights (n,)``, if set, are the importance weights of the rows (the diagonal of the
    book's ``W``, §4.2.3); ``None`` weighs every row 1.
    """

    phi: np.ndarray
    psi: np.ndarray
    rewards: np.ndarray
    episode: np.ndarray
    weights: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.rewards.shape[0]

    def subset(self, mask: np.ndarray) -> BellmanDesign:
        w = None if self.weights is None else self.weights[mask]
        return BellmanDesign(
            self.phi[mask], self.psi[mask], self.rewards[mask], self.episode[mask], w
        )

    @property
    def row_scaled(self) -> BellmanDesign:
        """The unweighted design whose rows are scaled by ``sqrt(w)``: every product the
        estimators form (``Psi^T W Psi``, ``Phi^T W Psi``, ``Phi^T W r``, ...) is then a plain
        one. Itself when there are no weights (not cached then: a design holding itself
        would be a reference cycle, its arrays freed only by the garbage collector)."""
        return self if self.weights is None else self._scaled

    @cached_property
    def _scaled(self) -> BellmanDesign:
        sw = np.sqrt(self.weights)
        return BellmanDesign(
            self.phi * sw[:, None], self.psi * sw[:, None], self.rewards * sw, self.episode
        )

    @cached_property
    def psi_gram(self) -> tuple[np.ndarray, np.ndarray]:
        """``Psi^T W Psi`` and ``Psi^T W r`` (cached: CV reuses a design for many ``lam``)."""
        d = self.row_scaled
        return d.psi.T @ d.psi, d.psi.T @ d.rewards

    @cached_property
    def projected(self) -> tuple[np.ndarray, np.ndarray]:
        """``M Psi`` and ``M r`` with ``M^T M = Phi (Phi^T Phi)^-1 Phi^T / n`` (cached)."""
        return _projected(self.row_scaled)


def _next_probabilities(
    features: StateActionCopy,
    policy: DiscretePolicy,
    next_states: np.ndarray,
    phi_next: np.ndarray,
) -> np.ndarray:
    """``pi(a' | s')`` per row, from ``phi_next`` when the policy uses the same state features."""
    shares_features = getattr(policy, "features", None) is not None and (
        policy.features.state_features is features.state_features
    )
    if shares_features:
        probs = policy.probabilities_from_state_features(phi_next)
    else:
        probs = policy.probabilities(next_states)
    if probs.shape[1] != features.n_actions:
        raise ValueError(
            f"policy has {probs.shape[1]} actions, features were built for {features.n_actions}"
        )
    return probs


def _expected_next_features(
    features: StateActionCopy,
    policy: DiscretePolicy,
    next_states: np.ndarray,
    phi_next: np.ndarray,
) -> np.ndarray:
    """``E_{pi(a'|s')}[phi(s', a')]`` per row, in the copy layout of eq. (3.1)."""
    probs = _next_probabilities(features, policy, next_states, phi_next)
    return features.mix_over_actions(phi_next, probs)


@dataclass(frozen=True)
class _Groups:
    """Rows sharing a key, stored group after group: ``rows`` (each group's rows in
    ascending order), the groups' ``starts`` in ``rows`` and their ``counts`` (all >= 2)."""

    rows: np.ndarray
    starts: np.ndarray
    counts: np.ndarray


def _groups(keys: np.ndarray) -> _Groups | None:
    """The groups of more than one row with identical ``keys``; ``None`` when none repeat.

    Continuous states rarely repeat, so the first key column is sorted alone first; only the
    rows whose first column takes a repeated value are then sorted on all columns (a stable
    sort of those rows in their original order, so each group's rows stay ascending).
    """
    return _groups_of(keys[:, 0], keys.__getitem__)


def _groups_of(column: np.ndarray, keys_of: Callable[[np.ndarray], np.ndarray]) -> _Groups | None:
    """:func:`_groups` from the first key column and ``keys_of(rows)``, the full keys of
    some rows (only the rows whose first key repeats are ever asked for)."""
    if column.shape[0] < 2:
        return None
    first = np.sort(column)
    tied = first[1:] == first[:-1]
    if not tied.any():
        return None
    repeated = np.unique(first[1:][tied])
    where = np.minimum(np.searchsorted(repeated, column), repeated.size - 1)
    cand = np.flatnonzero(repeated[where] == column)
    cand_keys = keys_of(cand)
    sub = np.lexsort(cand_keys.T[::-1])
    sorted_keys = cand_keys[sub]
    new_group = np.empty(sub.size, dtype=bool)
    new_group[0] = True
    new_group[1:] = np.any(sorted_keys[1:] != sorted_keys[:-1], axis=1)
    starts = np.flatnonzero(new_group)
    counts = np.diff(np.append(starts, sub.size))
    if counts.max() == 1:
        return None
    shared = np.repeat(counts > 1, counts)
    rows = cand[sub][shared]
    sub_counts = counts[counts > 1]
    sub_starts = np.concatenate([[0], np.cumsum(sub_counts)[:-1]])
    return _Groups(rows, sub_starts, sub_counts)


def _pool(groups: _Groups | None, values: np.ndarray, out: np.ndarray | None = None):
    """Each grouped row of ``values`` replaced by its group's mean (in ``out``, default a
    copy; ``values`` itself is returned when there are no groups and no ``out``)."""
    if groups is None:
        if out is None:
            return values
        out[...] = values
        return out
    means = np.add.reduceat(values[groups.rows], groups.starts, axis=0) / groups.counts[:, None]
    if out is None:
        out = values.copy()
    elif out is not values:
        out[...] = values
    out[groups.rows] = np.repeat(means, groups.counts, axis=0)
    return out


def _group_mean(keys: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Replace each row of ``values`` by the mean over the rows with identical ``keys``
    (``values`` itself when no two keys are equal)."""
    return _pool(_groups(keys), values)


class FixedBatch:
    """What a design needs from a batch of episodes that does not depend on the policy:
    the transitions, the state features of every state (``s_t`` and ``s_{t+1}`` share one
    evaluation), ``phi(s, a)`` and the groups of equal ``(s, a)`` of the ``psi-hat``
    pooling. Offline policy iteration evaluates every policy on one batch, so it builds this
    once and :meth:`design` per round costs only the next-state expectation and ``psi``.
    """

    def __init__(
        self,
        episodes: Episodes,
        features: StateActionCopy,
        pool: bool = True,
        phi_out: np.ndarray | None = None,
    ):
        """``phi_out``, an ``(n, B)`` float64 C-contiguous array, receives ``phi(s, a)``
        (for the copy layout of eq. 3.1; other layouts build their own)."""
        if not episodes.discrete:
            raise ValueError("LSPI needs discrete actions (Episodes with n_actions set)")
        if episodes.n_actions != features.n_actions:
            raise ValueError(
                f"episodes have {episodes.n_actions} actions, features {features.n_actions}"
            )
        self.episodes, self.features = episodes, features
        n, t = episodes.n_episodes, episodes.horizon
        # Every state s_t, time-major: its first n t rows are the transitions' s_t and its
        # last n t rows their s_{t+1}, so Episodes.transitions() is these views (the same
        # arrays, without copying the states twice more).
        states = episodes.states.transpose(1, 0, 2).reshape(n * (t + 1), episodes.state_dim)
        actions = episodes.actions.transpose(1, 0, 2).reshape(n * t, episodes.action_dim)[:, 0]
        self.tr = tr = Transitions(
            states[: n * t],
            actions,
            episodes.rewards.T.reshape(n * t),
            states[n:],
            np.tile(np.arange(n), t),
            np.repeat(np.arange(t), n),
        )
        phi_all = features.state_features(states)
        self.phi_s, self.phi_next = phi_all[: n * t], phi_all[n:]
        if phi_out is not None and _copy_layout(features, "from_state_features"):
            self.phi = _copy_into(phi_out, self.phi_s, actions, features.n_actions)
        else:
            self.phi = features.from_state_features(self.phi_s, actions)
        self.groups = None
        if pool:
            self.groups = _groups_of(
                tr.states[:, 0],
                lambda rows: np.column_stack([tr.states[rows], actions[rows].astype(float)]),
            )
        self._buffer: np.ndarray | None = None

    def next_probabilities(self, policy: DiscretePolicy) -> np.ndarray:
        """``pi(a' | s_{t+1})`` for every row, from the stored next-state features when the
        policy shares them."""
        return _next_probabilities(self.features, policy, self.tr.next_states, self.phi_next)

    def design(
        self,
        policy: DiscretePolicy,
        gamma: float,
        importance: str = "none",
        nu: float = 1.0,
        probs: np.ndarray | None = None,
        reuse: bool = False,
        out: np.ndarray | None = None,
    ) -> BellmanDesign:
        """The design for ``policy``; ``probs`` are its :meth:`next_probabilities` if known.

        ``reuse`` writes ``psi`` into one buffer kept by the batch (the previous design's
        ``psi`` is overwritten): for a loop that solves each design before the next.
        ``out``, an ``(n, B)`` float64 C-contiguous array, receives ``psi`` instead (for the
        copy layout of eq. 3.1).
        """
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        if probs is None:
            probs = self.next_probabilities(policy)
        m = self.features.n_actions
        n, p = self.phi_next.shape
        # psi = phi - gamma E_pi[phi(s', a')] in one buffer: E in the copy layout (column
        # j m + a is phi_j(s') pi(a | s'), written one action at a time, twice as fast as
        # one broadcast with an inner loop of m), pooled, scaled and subtracted in place.
        if _copy_layout(self.features, "mix_over_actions"):
            if out is not None:
                psi = out.reshape(n, p, m)
            elif reuse and self._buffer is not None:
                psi = self._buffer
            else:
                psi = np.empty((n, p, m))
            if reuse and out is None:
                self._buffer = psi
            for a in range(m):
                np.multiply(self.phi_next, probs[:, a, None], out=psi[:, :, a])
            psi = psi.reshape(n, p * m)
        else:  # another layout (e.g. shifted graph features): the features' own mixing
            psi = self.features.mix_over_actions(self.phi_next, probs)
        if self.groups is not None:
            _pool(self.groups, psi, out=psi)
        np.multiply(psi, gamma, out=psi)
        np.subtract(self.phi, psi, out=psi)
        weights = _row_weights(self.episodes, policy, importance, nu)
        return BellmanDesign(self.phi, psi, self.tr.rewards, self.tr.episode, weights)


def _copy_layout(features: StateActionCopy, method: str) -> bool:
    """Whether ``features`` keeps :class:`StateActionCopy`'s own ``method`` (the copy layout
    of eq. 3.1, column ``j m + a``), which this module may then compute in place."""
    return getattr(type(features), method, None) is getattr(StateActionCopy, method)


def _copy_into(
    out: np.ndarray, phi_s: np.ndarray, actions: np.ndarray, n_actions: int
) -> np.ndarray:
    """:meth:`StateActionCopy.from_state_features` written into ``out`` ``(n, p m)``."""
    n, p = phi_s.shape
    a = as_action_indices(actions, n, n_actions)
    phi = out.reshape(n, p, n_actions)
    phi.fill(0.0)
    phi[np.arange(n), :, a] = phi_s
    return out


_WORKSPACE_BYTES = 64 * 2**20
"""The most memory :func:`fit_q` keeps between calls: buffers for ``phi`` and ``psi``."""
_workspace: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
_workspace_lock = threading.Lock()


def _take_workspace(n: int, b: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Two ``(n, b)`` buffers for one :func:`fit_q` call, the kept ones if there are, or
    ``None`` when they would exceed :data:`_WORKSPACE_BYTES`.

    Repeated calls of the same shape (a benchmark, on-policy iteration with a fixed number of
    episodes, an experiment's trials) would otherwise allocate ``phi`` and ``psi`` afresh
    each time, and arrays of megabytes come from memory the allocator has just returned to
    the system (glibc's mmap and trim thresholds): every page faults in again when first
    written. A buffer is taken out of the cache while in use, so concurrent calls never
    share one.
    """
    if 2 * n * b * 8 > _WORKSPACE_BYTES:
        return None
    with _workspace_lock:
        kept = _workspace.pop((n, b), None)
    return kept if kept is not None else (np.empty((n, b)), np.empty((n, b)))


def _give_workspace(buffers: tuple[np.ndarray, np.ndarray]) -> None:
    """Keep ``buffers`` for the next call of their shape (the newest shapes first, within
    :data:`_WORKSPACE_BYTES` in all)."""
    with _workspace_lock:
        _workspace[buffers[0].shape] = buffers
        while sum(2 * v[0].nbytes for v in _workspace.values()) > _WORKSPACE_BYTES:
            del _workspace[next(iter(_workspace))]


def bellman_design(
    episodes: Episodes,
    features: StateActionCopy,
    policy: DiscretePolicy,
    gamma: float,
    pool_same_state_action: bool = True,
    importance: str = "none",
    nu: float = 1.0,
) -> BellmanDesign:
    """Design matrices ``Phi``, ``Psi-hat``, rewards ``r`` and weights for evaluating ``policy``.

    Parameters
    ----------
    episodes:
        Discrete-action samples from any behaviour policy; the importance-weighted schemes
        need their ``logp_behavior``.
    features:
        ``phi(s, a)`` as state features copied over the action set (eq. 3.1).
    policy:
        The policy ``pi`` whose Q-function is estimated; only ``probabilities`` is used.
    gamma:
        Discount factor in ``[0, 1]``; ``gamma = 1`` (no discount, as in the acrobot of §6.3)
        is allowed because the episodes are finite.
    pool_same_state_action:
        Average the next-state term over all samples from the same ``(s, a)``, the
        ``psi-hat`` of §2.2.2. With continuous states every ``(s, a)`` is unique and this is
        a no-op; ``False`` uses each sample's own next state. The pooled average is
        unweighted also under importance weighting, as in §4.1: ``p(s'|s,a)`` does not
        depend on the policy, so every sample from ``(s, a)`` is a draw from it.
    importance:
        ``"none"`` (NIW, plain LSPI), ``"episodic"`` (EIW, §4.2.1), ``"per_decision"``
        (PIW, §4.2.2) or ``"adaptive"`` (AIW, §4.2.3): the row weights of
        :func:`statrl_drake.importance.log_step_weights` for ``policy`` over the behaviour.
    nu:
        The flattening of ``"adaptive"``, in ``[0, 1]``; ``nu = 0`` gives no weights at all
        (exactly plain LSPI), ``nu = 1`` the per-decision weights.

    The weights are scaled to mean 1 over the rows (computed in log space, so long
    horizons cannot overflow). Unregularised, ``theta`` does not depend on that scale; with
    ridge or LASSO it keeps ``lam`` on the same footing as without weights.
    """
    return FixedBatch(episodes, features, pool_same_state_action).design(
        policy, gamma, importance, nu
    )


def _row_weights(
    episodes: Episodes, policy: DiscretePolicy, importance: str, nu: float
) -> np.ndarray | None:
    """Mean-one importance weights in the design's time-major row order, or ``None``."""
    if importance not in iw.IMPORTANCE_SCHEMES:
        raise ValueError(f"importance must be one of {iw.IMPORTANCE_SCHEMES}, got {importance!r}")
    if importance == "adaptive" and not (np.isfinite(nu) and 0.0 <= nu <= 1.0):
        raise ValueError(f"nu must be in [0, 1], got {nu}")
    if importance == "none" or (importance == "adaptive" and nu == 0.0):
        if importance == "none" and nu != 1.0:
            raise ValueError(f"nu is the flattening of importance='adaptive'; got nu={nu}")
        return None
    if episodes.logp_behavior is None:
        raise ValueError(
            f"importance={importance!r} needs episodes.logp_behavior (the behaviour policy's "
            "log-probabilities of the taken actions); these episodes have none"
        )
    target = iw.target_log_probs(policy, episodes)
    log_w = iw.log_step_weights(target, episodes.logp_behavior, importance, nu)
    if np.all(log_w == -np.inf):
        raise ValueError("every importance weight is 0: the evaluated policy never takes the "
                         "sampled actions")  # fmt: skip
    return iw.weights(log_w.T.reshape(-1), normalize=True)


@dataclass(frozen=True)
class LSPIFit:
    """One policy evaluation: ``theta`` and the diagnostics of the solve."""

    theta: np.ndarray
    estimator: str
    regularizer: str
    lam: float
    condition: float
    jitter: float
    loss: str = "squared"
    solver: RobustFit | None = None
    """The loss program's solution and solver report for a loss other than squared (ch. 6)."""


def _projected(design: BellmanDesign) -> tuple[np.ndarray, np.ndarray]:
    """``M Psi`` and ``M r`` with ``M^T M = Phi (Phi^T Phi)^-1 Phi^T`` restricted to data."""
    gram_phi = design.phi.T @ design.phi / design.n
    gram_phi = gram_phi + 1e-12 * max(np.trace(gram_phi), 1e-300) * np.eye(gram_phi.shape[0])
    chol = np.linalg.cholesky(gram_phi)
    # (Phi^T Psi)/n and (Phi^T r)/n whitened by the Cholesky factor of Phi^T Phi / n.
    m_psi = np.linalg.solve(chol, design.phi.T @ design.psi / design.n)
    m_r = np.linalg.solve(chol, design.phi.T @ design.rewards / design.n)
    return m_psi, m_r


def solve_q(
    design: BellmanDesign,
    estimator: str = "bellman_residual",
    regularizer: str = "none",
    lam: float = 0.0,
    lasso_method: str = "clarabel",
    loss: str = "squared",
    loss_params: dict | None = None,
) -> LSPIFit:
    """Estimate ``theta`` from a :class:`BellmanDesign` (eq. 2.2 or LSTD-Q, §2.2.2-2.2.3).

    ``loss`` other than ``"squared"`` fits the Bellman-residual model under a loss of ch. 6
    (``"absolute"`` is LAPI's, §6.2.1) as a convex program; see
    :mod:`statrl_drake.value.robust` for the losses and their ``loss_params``.
    """
    if loss != "squared":
        return _solve_robust(design, estimator, regularizer, lam, loss, loss_params)
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")
    if regularizer not in REGULARIZERS:
        raise ValueError(f"regularizer must be one of {REGULARIZERS}, got {regularizer!r}")
    if not (np.isfinite(lam) and lam >= 0):
        raise ValueError(f"lam must be a finite number >= 0, got {lam}")
    lam_eff = 0.0 if regularizer == "none" else float(lam)
    n, b = design.n, design.phi.shape[1]
    cond, jitter = np.nan, 0.0
    if estimator == "bellman_residual":
        gram, xty = design.psi_gram
        if regularizer == "lasso":
            theta = solvers.lasso(gram, xty, n, lam_eff, method=lasso_method)
        else:
            theta, info = solvers.ridge(gram, xty, n, lam_eff, name="Psi^T Psi (eq. 2.2)")
            cond, jitter = info.condition, info.jitter
    else:
        if regularizer == "lasso":
            m_psi, m_r = design.projected
            # ||M (Psi theta - r)||^2 with M of B rows: a B-sample LASSO scaled back to 1/n.
            theta = solvers.lasso(m_psi.T @ m_psi, m_psi.T @ m_r, 1, lam_eff, method=lasso_method)
        else:
            d = design.row_scaled
            a = d.phi.T @ d.psi / n + lam_eff * np.eye(b)
            theta, info = solvers.guarded_solve(
                a, d.phi.T @ d.rewards / n, name="Phi^T Psi (LSTD-Q)"
            )
            cond, jitter = info.condition, info.jitter
    if not np.all(np.isfinite(theta)):
        raise FloatingPointError("policy evaluation produced a non-finite theta")
    return LSPIFit(theta, estimator, regularizer, lam_eff, cond, jitter)


def _solve_robust(
    design: BellmanDesign,
    estimator: str,
    regularizer: str,
    lam: float,
    loss: str,
    loss_params: dict | None,
) -> LSPIFit:
    from statrl_drake.value.robust import solve_loss

    if estimator != "bellman_residual":
        raise ValueError(
            f"loss={loss!r} fits the Bellman-residual model (ch. 6); estimator must be "
            f"'bellman_residual', got {estimator!r}"
        )
    fit = solve_loss(
        design.psi,
        design.rewards,
        loss,
        loss_params,
        weights=design.weights,
        regularizer=regularizer,
        lam=lam,
    )
    lam_eff = 0.0 if regularizer == "none" else float(lam)
    return LSPIFit(fit.theta, estimator, regularizer, lam_eff, np.nan, 0.0, loss, fit)


def fit_q(
    episodes: Episodes,
    features: StateActionCopy,
    policy: DiscretePolicy,
    gamma: float,
    estimator: str = "bellman_residual",
    regularizer: str = "none",
    lam: float = 0.0,
    pool_same_state_action: bool = True,
    importance: str = "none",
    nu: float = 1.0,
    loss: str = "squared",
    loss_params: dict | None = None,
) -> LSPIFit:
    """Policy evaluation by least squares: :func:`bellman_design` then :func:`solve_q`.

    ``importance`` and ``nu`` make it off-policy (§4.2): ``fit_q(..., importance="adaptive",
    nu=0.5)`` is the AIW estimator ``theta-hat_AIW`` of §4.2.3.

    With the squared loss the design never leaves the call, so ``phi`` and ``psi`` are built
    in buffers the module keeps for the next call of the same shape (at most
    ``_WORKSPACE_BYTES``, 64 MB, in all; larger designs are allocated per call) and
    importance weights scale their rows in place. The numbers are those of
    :func:`bellman_design` and :func:`solve_q`, and the returned fit shares no memory with
    the buffers.
    """
    if loss != "squared":  # the loss program gets the design itself
        design = bellman_design(
            episodes, features, policy, gamma, pool_same_state_action, importance, nu
        )
        return solve_q(design, estimator, regularizer, lam, loss=loss, loss_params=loss_params)
    # The design does not leave this call, so it is built in kept buffers (see
    # _take_workspace) and row-scaled in place; they are kept again only after a
    # successful solve, whose theta is a new array.
    buffers = None
    if _copy_layout(features, "from_state_features") and _copy_layout(features, "mix_over_actions"):
        buffers = _take_workspace(episodes.n_episodes * episodes.horizon, features.n_features)
    phi_out, psi_out = buffers if buffers is not None else (None, None)
    batch = FixedBatch(episodes, features, pool_same_state_action, phi_out=phi_out)
    design = batch.design(policy, gamma, importance, nu, out=psi_out)
    if buffers is not None and design.weights is not None:
        design = _scale_rows_in_place(design)
    fit = solve_q(design, estimator, regularizer, lam)
    if buffers is not None:
        del design, batch
        _give_workspace(buffers)
    return fit


def _scale_rows_in_place(design: BellmanDesign) -> BellmanDesign:
    """:attr:`BellmanDesign.row_scaled`, with ``phi`` and ``psi`` scaled in their buffers."""
    sw = np.sqrt(design.weights)[:, None]
    np.multiply(design.phi, sw, out=design.phi)
    np.multiply(design.psi, sw, out=design.psi)
    return BellmanDesign(design.phi, design.psi, design.rewards * sw[:, 0], design.episode)


def improve(
    features: StateActionCopy,
    theta: np.ndarray,
    rule: str = "greedy",
    epsilon: float = 0.1,
    tau: float = 1.0,
) -> DiscretePolicy:
    """Policy improvement of §2.1.2: ``"greedy"``, ``"epsilon"`` or ``"gibbs"``."""
    if rule == "greedy":
        return GreedyPolicy(features, theta)
    if rule == "epsilon":
        return EpsilonGreedyPolicy(features, theta, epsilon=epsilon)
    if rule == "gibbs":
        return GibbsPolicy(features, theta, tau=tau)
    raise ValueError(f"rule must be 'greedy', 'epsilon' or 'gibbs', got {rule!r}")
