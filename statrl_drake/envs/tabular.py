"""Finite MDPs with exact ground truth: value iteration, policy evaluation, batched rollouts.

A :class:`TabularMDP` holds the whole model of a finite task (book §1.2): the transition
tensor ``P[s, a, s'] = p(s' | s, a)``, the reward tensor ``R[s, a, s'] = r(s, a, s')``, the
discount ``gamma`` and the initial distribution ``p0``. States are labelled ``1..S`` as in the
book; an :class:`~statrl_drake.data.Episodes` batch stores the label as a float state
(``ds = 1``), and array index ``i`` holds the state labelled ``i + 1``. Actions are indices
``0..A-1``.

Because the model is known, the quantities the book's illustrations compare against are
exact here: ``V*`` and ``Q*`` by value iteration, ``V^pi`` and ``Q^pi`` by one linear solve,
finite-horizon expected returns by backward recursion. Learners never import this module;
they see only the Episodes that :meth:`TabularMDP.rollout` produces.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from statrl_drake.data import Episodes, as_action_indices
from statrl_drake.features.base import as_state_batch
from statrl_drake.policies import DiscretePolicy
from statrl_drake.rollout import check_rng, episode_params

__all__ = ["TabularMDP", "PolicyLike"]

PolicyLike = DiscretePolicy | np.ndarray
"""A discrete policy object or an ``(S, A)`` table of action probabilities."""

_ROW_TOL = 1e-9


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


class TabularMDP:
    """A finite Markov decision process with its full model (book §1.2).

    Parameters
    ----------
    transitions:
        ``(S, A, S)`` array, ``transitions[s, a, s'] = p(s' | s, a)``; every ``[s, a]`` row must
        be a probability distribution.
    rewards:
        ``(S, A, S)`` array, ``rewards[s, a, s'] = r(s, a, s')``, the book's immediate reward of
        a transition.
    gamma:
        Discount factor in ``[0, 1)``.
    initial:
        ``(S,)`` initial-state distribution ``P(s_1)``; uniform over all states if ``None``.
    coordinates:
        Optional ``(S, d)`` positions of the states (e.g. maze grid cells), used by
        :meth:`coordinates_of` to feed Gaussian kernels over a geometry other than the label.
    action_names:
        Optional names of the actions (e.g. ``("L", "R")``), for display only.
    name:
        A short name for ``repr``.

    Attributes
    ----------
    n_states, n_actions:
        ``S`` and ``A``.
    state_labels:
        ``(S,)`` float labels ``1..S``, the value an Episodes state holds.
    """

    def __init__(
        self,
        transitions: np.ndarray,
        rewards: np.ndarray,
        gamma: float,
        initial: np.ndarray | None = None,
        coordinates: np.ndarray | None = None,
        action_names: Sequence[str] | None = None,
        name: str = "TabularMDP",
    ) -> None:
        p = np.array(transitions, dtype=float, copy=True)
        if p.ndim != 3 or p.shape[0] != p.shape[2] or p.shape[0] < 1 or p.shape[1] < 1:
            raise ValueError(f"transitions has shape {p.shape}, expected (S, A, S)")
        n_states, n_actions = p.shape[0], p.shape[1]
        if not np.all(np.isfinite(p)) or np.any(p < 0):
            raise ValueError("transitions must be finite and non-negative")
        row_sums = p.sum(axis=2)
        if not np.allclose(row_sums, 1.0, rtol=0.0, atol=_ROW_TOL):
            s, a = np.unravel_index(np.argmax(np.abs(row_sums - 1.0)), row_sums.shape)
            raise ValueError(
                f"transitions[{s}, {a}, :] sums to {row_sums[s, a]!r}, expected 1 "
                "(every p(. | s, a) must be a distribution)"
            )
        r = np.array(rewards, dtype=float, copy=True)
        if r.shape != p.shape:
            raise ValueError(f"rewards has shape {r.shape}, expected {p.shape} like transitions")
        if not np.all(np.isfinite(r)):
            raise ValueError("rewards contains NaN or inf")
        if not (np.isfinite(gamma) and 0.0 <= gamma < 1.0):
            raise ValueError(f"gamma must be in [0, 1), got {gamma}")
        p0 = (
            np.full(n_states, 1.0 / n_states)
            if initial is None
            else np.array(initial, dtype=float, copy=True)
        )
        if p0.shape != (n_states,):
            raise ValueError(f"initial has shape {p0.shape}, expected ({n_states},)")
        if np.any(p0 < 0) or not np.isclose(p0.sum(), 1.0, rtol=0.0, atol=_ROW_TOL):
            raise ValueError("initial must be a probability distribution over the states")
        if coordinates is not None:
            xy = np.array(coordinates, dtype=float, copy=True)
            if xy.ndim == 1:
                xy = xy[:, None]
            if xy.ndim != 2 or xy.shape[0] != n_states or not np.all(np.isfinite(xy)):
                raise ValueError(
                    f"coordinates has shape {xy.shape}, expected ({n_states}, d) finite"
                )
            coordinates = _readonly(xy)
        if action_names is not None:
            action_names = tuple(str(n) for n in action_names)
            if len(action_names) != n_actions:
                raise ValueError(
                    f"action_names has {len(action_names)} entries, expected {n_actions}"
                )
        self.n_states = n_states
        self.n_actions = n_actions
        self.gamma = float(gamma)
        self.transitions = _readonly(p)
        self.rewards = _readonly(r)
        self.initial = _readonly(p0)
        self.coordinates = coordinates
        self.action_names = action_names
        self.name = name
        self.state_labels = _readonly(np.arange(1, n_states + 1, dtype=float))
        # Cumulative rows for inverse-CDF sampling; the last column is forced to exactly 1 so
        # a uniform draw never falls past it through round-off.
        cdf = np.cumsum(p, axis=2)
        cdf[..., -1] = 1.0
        self._cdf = _readonly(cdf)
        p0_cdf = np.cumsum(p0)
        p0_cdf[-1] = 1.0
        self._p0_cdf = _readonly(p0_cdf)

    def __repr__(self) -> str:
        return f"{self.name}(S={self.n_states}, A={self.n_actions}, gamma={self.gamma:g})"

    # ------------------------------------------------------------ state labels
    def state_index(self, states: np.ndarray) -> np.ndarray:
        """Zero-based indices of a batch of state labels ``(M,)`` or ``(M, 1)``."""
        s = np.asarray(states, dtype=float)
        if s.ndim == 2 and s.shape[1] == 1:
            s = s[:, 0]
        if s.ndim != 1:
            raise ValueError(f"states has shape {np.shape(states)}, expected (M,) or (M, 1)")
        idx = np.rint(s).astype(np.int64) - 1
        if s.size and (
            not np.all(np.abs(s - (idx + 1)) < 1e-9) or idx.min() < 0 or idx.max() >= self.n_states
        ):
            raise ValueError(f"state labels must be integers in [1, {self.n_states}]")
        return idx

    def coordinates_of(self, states: np.ndarray) -> np.ndarray:
        """Positions ``(M, d)`` of a batch of state labels ``(M, 1)``.

        Pass as ``GaussianKernel(centers, sigma, transform=mdp.coordinates_of)`` to place
        kernels in the task's geometry (e.g. maze cells) rather than on the label axis.
        """
        if self.coordinates is None:
            raise ValueError(f"{self.name} has no coordinates")
        return self.coordinates[self.state_index(as_state_batch(states, 1))]

    # ------------------------------------------------------------- the model
    def expected_reward(self) -> np.ndarray:
        """``r(s, a) = sum_s' p(s' | s, a) r(s, a, s')``, shape ``(S, A)``."""
        return np.einsum("ijk,ijk->ij", self.transitions, self.rewards)

    def policy_table(self, policy: PolicyLike) -> np.ndarray:
        """The ``(S, A)`` table ``pi(a | s)`` of a policy over this MDP's states.

        A :class:`~statrl_drake.policies.DiscretePolicy` is queried on the state labels; an
        array is checked and returned as a copy.
        """
        if isinstance(policy, (np.ndarray, list, tuple)):
            table = np.array(policy, dtype=float, copy=True)
            if table.shape != (self.n_states, self.n_actions):
                raise ValueError(
                    f"policy table has shape {table.shape}, expected "
                    f"({self.n_states}, {self.n_actions})"
                )
        else:
            self._check_policy(policy)
            table = np.array(policy.probabilities(self.state_labels[:, None]), dtype=float)
            if table.shape != (self.n_states, self.n_actions):
                raise ValueError(
                    f"{type(policy).__name__}.probabilities returned shape {table.shape}, "
                    f"expected ({self.n_states}, {self.n_actions})"
                )
        if (
            not np.all(np.isfinite(table))
            or np.any(table < 0)
            or not np.allclose(table.sum(axis=1), 1.0, rtol=0.0, atol=_ROW_TOL)
        ):
            raise ValueError("every row of the policy table must be a distribution over actions")
        return table

    def _check_policy(self, policy: object) -> None:
        if not hasattr(policy, "sample") or not hasattr(policy, "n_actions"):
            raise TypeError(
                f"policy must be a DiscretePolicy (with sample and n_actions), "
                f"got {type(policy).__name__}"
            )
        if getattr(policy, "discrete", True) is False:
            raise TypeError(f"{self.name} has discrete actions; got a continuous policy")
        if int(policy.n_actions) != self.n_actions:
            raise ValueError(
                f"policy has n_actions={policy.n_actions}, expected {self.n_actions} "
                f"for {self.name}"
            )

    def state_transition_matrix(self, policy: PolicyLike) -> np.ndarray:
        """``P^pi[s, s'] = sum_a pi(a | s) p(s' | s, a)``, shape ``(S, S)``."""
        table = self.policy_table(policy)
        return np.einsum("ij,ijk->ik", table, self.transitions)

    # ---------------------------------------------------------- ground truth
    def bellman_q(self, q: np.ndarray, policy: PolicyLike | None = None) -> np.ndarray:
        """One application of a Bellman operator to ``Q (S, A)``.

        With a policy: ``(T^pi Q)(s, a) = r(s, a) + gamma sum_s' p(s'|s,a) sum_a' pi(a'|s')
        Q(s', a')`` (§2.1.1); without: the optimality operator with ``max_a'``.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_states, self.n_actions):
            raise ValueError(f"q has shape {q.shape}, expected ({self.n_states}, {self.n_actions})")
        v = q.max(axis=1) if policy is None else np.sum(self.policy_table(policy) * q, axis=1)
        return self.expected_reward() + self.gamma * self.transitions @ v

    def value_iteration(
        self, tol: float = 1e-12, max_iter: int = 100_000
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Optimal values by value iteration from ``V = 0``.

        Iterates ``Q <- r + gamma P max_a Q`` until the largest change of ``V`` is at most
        ``tol`` (then ``|V - V*| <= tol gamma / (1 - gamma)``).

        Returns
        -------
        V, Q, n_iter:
            ``V* (S,)``, ``Q* (S, A)`` and the number of sweeps made.

        Raises
        ------
        RuntimeError
            If ``max_iter`` sweeps do not reach ``tol``.
        """
        if not tol > 0:
            raise ValueError(f"tol must be positive, got {tol}")
        if int(max_iter) < 1:
            raise ValueError(f"max_iter must be >= 1, got {max_iter}")
        r = self.expected_reward()
        v = np.zeros(self.n_states)
        for n_iter in range(1, int(max_iter) + 1):
            q = r + self.gamma * self.transitions @ v
            v_new = q.max(axis=1)
            change = np.max(np.abs(v_new - v))
            v = v_new
            if change <= tol:
                return v, q, n_iter
        raise RuntimeError(
            f"value iteration did not converge in {max_iter} sweeps "
            f"(last change {change:.3g} > tol {tol:g})"
        )

    def optimal_action_mask(self, tol: float = 1e-9) -> np.ndarray:
        """``(S, A)`` bool: actions whose ``Q*(s, a)`` is within ``tol`` of ``max_a Q*(s, a)``.

        Several actions can be optimal in one state (two shortest paths in the maze); compare a
        learned policy against this set rather than against one greedy action.
        """
        _, q, _ = self.value_iteration()
        return q >= q.max(axis=1, keepdims=True) - tol

    def optimal_policy(self) -> np.ndarray:
        """Greedy action per state ``(S,)`` under ``Q*``; ties go to the lowest action index."""
        _, q, _ = self.value_iteration()
        # Compare after rounding-level tolerance, so float noise never breaks a true tie.
        mask = q >= q.max(axis=1, keepdims=True) - 1e-9
        return np.argmax(mask, axis=1)

    def policy_evaluation(self, policy: PolicyLike) -> tuple[np.ndarray, np.ndarray]:
        """Exact ``V^pi (S,)`` and ``Q^pi (S, A)`` by solving ``(I - gamma P^pi) V = r^pi``.

        ``Q^pi(s, a) = r(s, a) + gamma sum_s' p(s'|s, a) V^pi(s')``, the infinite-horizon
        state-action value of §2.1.1.
        """
        table = self.policy_table(policy)
        r = self.expected_reward()
        p_pi = np.einsum("ij,ijk->ik", table, self.transitions)
        r_pi = np.sum(table * r, axis=1)
        v = np.linalg.solve(np.eye(self.n_states) - self.gamma * p_pi, r_pi)
        q = r + self.gamma * self.transitions @ v
        return v, q

    def finite_horizon_values(self, policy: PolicyLike, horizon: int) -> np.ndarray:
        """``V_T^pi(s) = E[sum_{t=1}^T gamma^(t-1) r_t | s_1 = s]`` by backward recursion, ``(S,)``.

        The exact mean of :meth:`Episodes.returns` for rollouts of ``horizon`` steps started
        in ``s`` (the finite-horizon return of §1.2).
        """
        if int(horizon) < 0:
            raise ValueError(f"horizon must be >= 0, got {horizon}")
        table = self.policy_table(policy)
        p_pi = np.einsum("ij,ijk->ik", table, self.transitions)
        r_pi = np.sum(table * self.expected_reward(), axis=1)
        v = np.zeros(self.n_states)
        for _ in range(int(horizon)):
            v = r_pi + self.gamma * p_pi @ v
        return v

    def expected_return(self, policy: PolicyLike, horizon: int | None = None) -> float:
        """``E_{s_1 ~ p0}[V^pi(s_1)]``: infinite-horizon, or over ``horizon`` steps if given."""
        if horizon is None:
            v, _ = self.policy_evaluation(policy)
        else:
            v = self.finite_horizon_values(policy, horizon)
        return float(self.initial @ v)

    # --------------------------------------------------------------- sampling
    def sample_initial_indices(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` initial-state indices drawn from ``p0`` (zero-based), shape ``(n,)``."""
        u = check_rng(rng).random(int(n))
        return np.searchsorted(self._p0_cdf, u, side="right")

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 1)`` start-state labels drawn from ``p0`` (the draws of
        :meth:`sample_initial_indices`)."""
        return self.state_labels[self.sample_initial_indices(n, rng)][:, None]

    def _initial_indices(
        self, initial_states: np.ndarray | float | None, n: int, rng: np.random.Generator
    ) -> np.ndarray:
        if initial_states is None:
            return self.sample_initial_indices(n, rng)
        labels = np.asarray(initial_states, dtype=float)
        if labels.ndim == 0:
            labels = np.full(n, float(labels))
        if labels.shape not in ((n,), (n, 1)):
            raise ValueError(
                f"initial_states has shape {labels.shape}, expected a label or ({n},) labels"
            )
        return self.state_index(labels.reshape(n))

    def rollout(
        self,
        policy: DiscretePolicy,
        n_episodes: int,
        horizon: int,
        rng: np.random.Generator,
        *,
        initial_states: np.ndarray | float | None = None,
        param_sampler=None,
    ) -> Episodes:
        """Collect ``n_episodes`` episodes of ``horizon`` steps (the procedure of fig. 1.11).

        All episodes advance together: one policy call and one uniform draw per time step
        for the whole batch; the next state comes from the inverse CDF of ``p(. | s, a)``.

        Parameters
        ----------
        policy:
            A discrete policy with ``sample(states (M, 1), rng) -> (M,)`` over this MDP's
            ``n_actions``. Its ``log_prob`` fills ``logp_behavior`` when it has one.
        n_episodes, horizon:
            ``N >= 1`` and ``T >= 1``.
        rng:
            A numpy Generator; the same seed gives the same episodes.
        initial_states:
            Optional start labels: one label for all episodes or ``(N,)`` labels. ``None``
            draws them from ``p0``.
        param_sampler:
            Optional :class:`~statrl_drake.rollout.Sampler` of one parameter vector per
            episode (drawn after the start states), for a policy with
            ``sample_with_params``; stored in ``policy_params``.
        """
        rng = check_rng(rng)
        self._check_policy(policy)
        n, t_max = int(n_episodes), int(horizon)
        if n < 1:
            raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
        if t_max < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        idx = np.empty((n, t_max + 1), dtype=np.int64)
        actions = np.empty((n, t_max), dtype=np.int64)
        logp = np.empty((n, t_max))
        has_logp = True
        idx[:, 0] = self._initial_indices(initial_states, n, rng)
        thetas = episode_params(policy, param_sampler, n, rng)
        has_logp = thetas is None
        for t in range(t_max):
            s = idx[:, t]
            labels = self.state_labels[s][:, None]
            raw = policy.sample(labels, rng) if thetas is None else policy.sample_with_params(
                labels, thetas
            )  # fmt: skip
            a = as_action_indices(raw, n, self.n_actions, "policy.sample")
            actions[:, t] = a
            if has_logp:
                try:
                    logp[:, t] = policy.log_prob(labels, a)
                except NotImplementedError:
                    has_logp = False
            u = rng.random(n)[:, None]
            cdf = self._cdf[s, a]
            idx[:, t + 1] = (u >= cdf).sum(axis=1)
        rewards = self.rewards[idx[:, :-1], actions, idx[:, 1:]]
        return Episodes(
            self.state_labels[idx],
            actions,
            rewards,
            n_actions=self.n_actions,
            logp_behavior=logp if has_logp else None,
            policy_params=thetas,
        )
