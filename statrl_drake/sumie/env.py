"""The brush agent as a learning task (book §7.4.2.4): the training queue and stroke drawing.

:class:`BrushEnv` is the batched numpy environment REINFORCE trains on. It keeps ``N``
brushes, one per episode slot, working through the queue of training shapes:

- slot ``n`` begins at the start point of shape ``n mod K`` (``K`` shapes in the queue),
  moving towards the end point;
- the next episode of a slot starts from the last footprint of its previous episode if that
  episode moved well, or from the start point of the same shape if it was blocked (the
  start-footprint rule of §7.4.2.4); "moved well" is our reading: no blocked move and the
  last footprint not over the boundary (``|d| <= 1``);
- a brush that finishes its shape within an episode continues, in the same episode, at the
  start point of the next shape of the queue (so every step of a T-step episode is drawing
  and can earn close to the reward 1 of Figure 7.9's upper limit).

The env is therefore stateful between ``rollout`` calls; :meth:`BrushEnv.reset_queue`
restores the first-episode positions. Its randomness is only the policy's: per step one call
``policy.sample(states (N, 6), rng)``.

:func:`draw` applies a policy to one shape from its start point until the end point (or a
step cap), as in the test session, and returns the footprints for rendering.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from statrl_drake.data import Episodes
from statrl_drake.features import LinearStateFeatures
from statrl_drake.policies import GaussianLinearPolicy
from statrl_drake.sumie import brush as _b

__all__ = [
    "BrushEnv",
    "Stroke",
    "draw",
    "initial_policy",
    "discounted_return",
    "train",
    "policy_with",
]


def initial_policy(sigma: float = 2.0) -> GaussianLinearPolicy:
    """The book's start ``theta = (mu, sigma) = (0, 0, 0, 0, 0, 0, 2)`` (§7.4.3): a Gaussian
    policy (eq. 7.1) on the six state features, ``a ~ N(mu^T s, sigma^2)``."""
    return GaussianLinearPolicy(LinearStateFeatures(_b.STATE_DIM), action_dim=1, sigma=sigma)


def discounted_return(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``sum_t gamma^t r_t`` over the last axis."""
    r = np.asarray(rewards, dtype=float)
    return r @ (gamma ** np.arange(r.shape[-1]))


class BrushEnv:
    """REINFORCE's environment: ``N`` brushes on a queue of shapes (module docstring).

    Observation: the six features ``(omega, phi, d, kappa1, kappa2, l)``. Action: the
    turning angle (rad) relative to the medial axis. Dynamics, reward: :mod:`.brush`.

    Parameters
    ----------
    shapes
        The training queue (a sequence of :class:`~statrl_drake.sumie.shapes.StrokeShape`
        or a :class:`~statrl_drake.sumie.brush.ShapeBank`).
    style : {"upright", "oblique"}
    capacity : int
        Earlier circles of a stroke the coverage label looks at (the most recent ones; 64
        moves of r/3 reach about twenty radii back, beyond any backward move's leading rim).
    reward : {"graded", "capped"}
        The reading of the reward (:mod:`.brush`).
    """

    action_dim = 1
    state_dim = _b.STATE_DIM

    def __init__(
        self,
        shapes,
        style: str = "upright",
        capacity: int = 64,
        reward: str = _b.DEFAULT_REWARD,
    ) -> None:
        self.bank = shapes if isinstance(shapes, _b.ShapeBank) else _b.ShapeBank.of(shapes)
        _b.check_style(style)
        _b.check_reward(reward)
        self.style = style
        self.reward = reward
        self.capacity = int(capacity)
        self._state: _b.BrushState | None = None
        self._obs: np.ndarray | None = None
        self._queue: np.ndarray | None = None

    def reset_queue(self) -> None:
        """Forget the slots' positions: the next rollout starts at the queue's start points."""
        self._state = None

    def _fresh(self, shape_index: np.ndarray) -> tuple[_b.BrushState, np.ndarray]:
        st = _b.start_state(self.bank, shape_index, self.style, self.capacity)
        return st, _b.features(self.bank, st)

    def rollout(
        self,
        policy,
        n_episodes: int,
        horizon: int,
        rng: np.random.Generator,
        *,
        initial_states=None,
        param_sampler=None,
    ) -> Episodes:
        """``n_episodes`` episodes of ``horizon`` moves, continuing the slots' strokes.

        The Env protocol's signature; the brush's start states are where its slots' strokes
        left off, so ``initial_states`` and ``param_sampler`` must be ``None``.
        """
        if initial_states is not None or param_sampler is not None:
            raise ValueError(
                "the brush continues its slots' strokes: rollout takes no initial_states, "
                "and no param_sampler (its policies are not drawn per episode)"
            )
        n, t_max = int(n_episodes), int(horizon)
        if n < 1 or t_max < 1:
            raise ValueError(f"n_episodes and horizon must be >= 1, got {n_episodes}, {horizon}")
        if self._state is None or self._state.shape.shape[0] != n:
            self._queue = np.arange(n) % len(self.bank)
            self._state, self._obs = self._fresh(self._queue)
        state, obs = self._state, self._obs
        states = np.empty((n, t_max + 1, self.state_dim))
        actions = np.empty((n, t_max, 1))
        rewards = np.empty((n, t_max))
        any_blocked = np.zeros(n, bool)
        states[:, 0] = obs
        for t in range(t_max):
            a = np.asarray(policy.sample(obs, rng), dtype=float).reshape(n, 1)
            actions[:, t] = a
            state, obs, r, blocked, finished = _b.step(
                self.bank, state, a[:, 0], self.style, self.reward
            )
            rewards[:, t] = r
            any_blocked |= blocked
            if finished.any():
                rows = np.flatnonzero(finished)
                self._queue[rows] = (self._queue[rows] + 1) % len(self.bank)
                fresh, fobs = self._fresh(self._queue[rows])
                state.assign(rows, fresh)
                obs = obs.copy()
                obs[rows] = fobs
            states[:, t + 1] = obs
        logp = np.asarray(
            policy.log_prob(states[:, :-1].reshape(-1, self.state_dim), actions.reshape(-1, 1))
        ).reshape(n, t_max)
        # The start-footprint rule: a slot whose episode was blocked, or that ended over the
        # boundary (|d| > 1), restarts at its shape's start point.
        restart = any_blocked | (np.abs(obs[:, 2]) > 1.0)
        if restart.any():
            rows = np.flatnonzero(restart)
            fresh, fobs = self._fresh(self._queue[rows])
            state.assign(rows, fresh)
            obs = obs.copy()
            obs[rows] = fobs
        self._state, self._obs = state, obs
        return Episodes(states=states, actions=actions, rewards=rewards, logp_behavior=logp)


@dataclass(frozen=True)
class Stroke:
    """A drawn stroke: the footprints (start included) and what each move earned.

    ``centres (F, 2)``, ``radii (F,)``, ``tips (F, 2)``, ``headings (F,)``, ``rewards
    (F - 1,)``, ``blocked (F - 1,)``, ``finished`` (the end point was reached).
    """

    centres: np.ndarray
    radii: np.ndarray
    tips: np.ndarray
    headings: np.ndarray
    rewards: np.ndarray
    blocked: np.ndarray
    finished: bool

    def discounted_return(self, gamma: float, horizon: int | None = None) -> float:
        r = self.rewards if horizon is None else self.rewards[:horizon]
        return float(discounted_return(r, gamma))


def draw(
    shapes,
    policy,
    style: str,
    rng: np.random.Generator | None = None,
    max_steps: int = 200,
    greedy: bool = True,
    reward: str = _b.DEFAULT_REWARD,
) -> list[Stroke]:
    """Draw each shape from its start point with the policy (the test session of §7.4.2.4).

    All shapes are drawn at once (one batched step per move). ``greedy`` uses the policy's
    mean action (the learned stroke); otherwise actions are sampled with ``rng``. A brush
    stops at the end point or after ``max_steps`` moves, or once it has been blocked three
    times in a row (it cannot get out). ``reward``: the reading of the reward the moves
    are scored with (:mod:`.brush`).
    """
    bank = shapes if isinstance(shapes, _b.ShapeBank) else _b.ShapeBank.of(shapes)
    n = len(bank)
    state = _b.start_state(bank, np.arange(n), style, capacity=max_steps + 1)
    obs = _b.features(bank, state)

    def snapshot(st):
        return st.centre.copy(), st.radius.copy(), st.tip.copy(), st.heading.copy()

    log = [snapshot(state)]
    rewards, blocked_log = [], []
    active = np.ones(n, bool)
    done = np.zeros(n, bool)
    stuck = np.zeros(n, int)
    length = np.zeros(n, int)
    for _ in range(max_steps):
        if greedy:
            a = np.asarray(policy.mean(obs), dtype=float).reshape(n)
        else:
            a = np.asarray(policy.sample(obs, rng), dtype=float).reshape(n)
        state, obs, r, blocked, finished = _b.step(bank, state, a, style, reward)
        rewards.append(np.where(active, r, 0.0))
        blocked_log.append(blocked & active)
        log.append(snapshot(state))
        length += active
        stuck = np.where(blocked, stuck + 1, 0)
        done |= finished & active
        active &= ~finished & (stuck < 3)
        if not active.any():
            break
    out = []
    for i in range(n):
        f = int(length[i]) + 1
        out.append(
            Stroke(
                centres=np.array([c[i] for c, _, _, _ in log[:f]]),
                radii=np.array([r[i] for _, r, _, _ in log[:f]]),
                tips=np.array([q[i] for _, _, q, _ in log[:f]]),
                headings=np.array([h[i] for _, _, _, h in log[:f]]),
                rewards=np.array([r[i] for r in rewards[: f - 1]]),
                blocked=np.array([b[i] for b in blocked_log[: f - 1]], dtype=bool),
                finished=bool(done[i]),
            )
        )
    return out


def train(
    shapes,
    style: str,
    *,
    n_iterations: int,
    n_episodes: int = 300,
    horizon: int = 32,
    gamma: float = 0.99,
    learning_rate: float = 0.1,
    sigma: float = 2.0,
    rng: np.random.Generator,
    callback=None,
    reward: str = _b.DEFAULT_REWARD,
):
    """Train the brush policy with REINFORCE and the optimal baseline (§7.2.2, §7.4.3).

    Starts from :func:`initial_policy` (``theta = (0, ..., 0, sigma)``) on a fresh
    :class:`BrushEnv` of ``shapes``; the step is the search drivers' default normalised one
    (a move of length ``learning_rate`` along the gradient; the book gives no step size);
    ``reward`` is the reading of the reward (:mod:`.brush`). Returns
    :class:`~statrl_drake.search.common.SearchResult`.
    """
    from statrl_drake.search import reinforce

    env = BrushEnv(shapes, style, reward=reward)
    return reinforce(
        env,
        initial_policy(sigma),
        n_iterations=n_iterations,
        n_episodes=n_episodes,
        horizon=horizon,
        gamma=gamma,
        learning_rate=learning_rate,
        rng=rng,
        baseline="optimal",
        callback=callback,
    )


def policy_with(params) -> GaussianLinearPolicy:
    """The brush policy with parameters ``params = (mu (6), sigma)``."""
    policy = initial_policy()
    policy.params = np.asarray(params, dtype=float)
    return policy
