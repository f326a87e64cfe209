"""The book's two classic control tasks as batched numpy: §4.5.1 and §4.5.2.

- :func:`pendulum_step`, :func:`pendulum_reward`: the swing-up inverted pendulum on a cart.
- :func:`mountain_car_step`, :func:`mountain_car_reward`: the mountain car.
- :class:`BookPendulum`, :class:`BookMountainCar`: batched environments on those functions with
  the common ``rollout(policy, n_episodes, horizon, rng) -> Episodes`` entry point.

The step functions map a batch of states ``(M, 2)`` and forces ``(M,)`` to the next states
``(M, 2)`` in one numpy expression. They are the single source of the dynamics: the Drake
LeafSystems of these tasks call them too, so both paths integrate the same equations.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from statrl_drake.data import Episodes
from statrl_drake.features.base import GaussianKernel, StateActionCopy, gaussian_grid_centers
from statrl_drake.rollout import check_rng, episode_params

__all__ = [
    "PendulumParams",
    "pendulum_step",
    "pendulum_reward",
    "MountainCarParams",
    "mountain_car_step",
    "mountain_car_reward",
    "BookPendulum",
    "BookMountainCar",
]

TWO_PI = 2.0 * math.pi
InitialStates = np.ndarray | Callable[[int, np.random.Generator], np.ndarray] | None


# ------------------------------------------------------------------ validation
def _check_states(states: np.ndarray, name: str = "states") -> np.ndarray:
    s = np.asarray(states, dtype=float)
    if s.ndim != 2 or s.shape[1] != 2:
        raise ValueError(f"{name} has shape {np.shape(states)}, expected (M, 2)")
    if not np.all(np.isfinite(s)):
        bad = int(np.argwhere(~np.isfinite(s))[0, 0])
        raise ValueError(f"{name} contains NaN or inf (first in row {bad})")
    return s


def _check_forces(forces: np.ndarray, m: int) -> np.ndarray:
    """Forces as ``(M,)``; ``(M, 1)`` (a continuous policy's output) and scalars are accepted."""
    f = np.asarray(forces, dtype=float)
    if f.ndim == 0:
        f = np.full(m, float(f))
    elif f.ndim == 2 and f.shape[1] == 1:
        f = f[:, 0]
    if f.shape != (m,):
        raise ValueError(f"forces has shape {np.shape(forces)}, expected ({m},) to match states")
    if not np.all(np.isfinite(f)):
        raise ValueError("forces contains NaN or inf")
    return f


def _check_positive(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{owner}.{name} must be a positive finite number, got {value}")


def _check_force_set(owner: str, forces) -> tuple[float, ...]:
    f = tuple(float(x) for x in forces)
    if not f or not all(math.isfinite(x) for x in f):
        raise ValueError(
            f"{owner}.forces must be a non-empty tuple of finite numbers, got {forces}"
        )
    return f


# ------------------------------------------------------------------- pendulum
@dataclass(frozen=True)
class PendulumParams:
    """Physical constants of the swing-up inverted pendulum, book §4.5.1.

    Attributes
    ----------
    cart_mass:
        Cart mass ``W`` [kg].
    pole_mass:
        Pole mass ``w`` [kg].
    length:
        Pole length ``d`` [m]. The book's equation writes both ``l`` (in ``4l/3``) and ``d``;
        this one number is used for both. In the Barto-style cart-pole equation this form
        comes from, ``l`` is the distance from the hinge to the pole's centre of mass (half
        the length of a uniform pole; ``4/3 l`` comes from its inertia about the hinge), so
        ``d = 0.5`` describes a uniform 1 m pole with its centre of mass 0.5 m from the hinge.
    gravity:
        Gravitational acceleration [m/s^2], the ``9.8`` of the equation.
    dt:
        Time step ``Delta t`` [s] of one RL step.
    forces:
        The discrete action set ``A`` [N]; action index ``i`` applies ``forces[i]``.
    """

    cart_mass: float = 8.0
    pole_mass: float = 2.0
    length: float = 0.5
    gravity: float = 9.8
    dt: float = 0.1
    forces: tuple[float, ...] = (50.0, -50.0, 0.0)

    def __post_init__(self) -> None:
        _check_positive(
            "PendulumParams",
            cart_mass=self.cart_mass,
            pole_mass=self.pole_mass,
            length=self.length,
            gravity=self.gravity,
            dt=self.dt,
        )
        object.__setattr__(self, "forces", _check_force_set("PendulumParams", self.forces))

    @property
    def alpha(self) -> float:
        """``alpha = 1 / (W + w)``."""
        return 1.0 / (self.cart_mass + self.pole_mass)


def pendulum_step(
    states: np.ndarray, forces: np.ndarray, params: PendulumParams = PendulumParams()
) -> np.ndarray:
    """One step of the swing-up pendulum, book §4.5.1, vectorised over a batch.

    With ``alpha = 1/(W + w)`` and ``l = d``::

        phidot' = phidot + dt * (g sin(phi) - alpha w d phidot^2 sin(2 phi) / 2
                                 + alpha cos(phi) a) / (4 l / 3 - alpha w d cos^2(phi))
        phi'    = phi + dt * phidot'

    The angle update uses the new velocity (semi-implicit Euler), as the book writes it.
    ``phi = 0`` is upright: the gravity term pushes away from it. The new angle is wrapped
    into ``[0, 2 pi)``, the book's angle range; the dynamics and reward are ``2 pi``-periodic,
    so wrapping changes nothing but the representation. The angular velocity is not clipped:
    the book's range ``[-pi, pi]`` is exceeded by a falling pole, and its kernel centres reach
    ``+-3 pi``.

    Parameters
    ----------
    states:
        ``(M, 2)`` states ``(phi, phidot)`` [rad, rad/s]; any real ``phi`` is accepted.
    forces:
        ``(M,)`` forces ``a`` on the cart [N] (``(M, 1)`` or a scalar are accepted too).
    params:
        The physical constants.

    Returns
    -------
    numpy.ndarray
        ``(M, 2)`` next states, ``phi'`` in ``[0, 2 pi)``.

    Raises
    ------
    ValueError
        If ``states`` is not ``(M, 2)``, ``forces`` does not match, or either is not finite.
    """
    s = _check_states(states)
    a = _check_forces(forces, s.shape[0])
    phi, phidot = s[:, 0], s[:, 1]
    alpha, w, d = params.alpha, params.pole_mass, params.length
    cos_phi = np.cos(phi)
    numerator = (
        params.gravity * np.sin(phi)
        - alpha * w * d * phidot**2 * np.sin(2.0 * phi) / 2.0
        + alpha * cos_phi * a
    )
    denominator = 4.0 * params.length / 3.0 - alpha * w * d * cos_phi**2
    phidot_next = phidot + numerator / denominator * params.dt
    phi_next = np.mod(phi + phidot_next * params.dt, TWO_PI)
    # mod of a tiny negative number rounds up to exactly 2 pi; keep the range half-open.
    phi_next[phi_next >= TWO_PI] = 0.0
    return np.stack([phi_next, phidot_next], axis=1)


def pendulum_reward(next_states: np.ndarray) -> np.ndarray:
    """``r(s, a, s') = cos(phi')``, book §4.5.1: ``1`` upright, ``-1`` hanging; ``(M,)``."""
    return np.cos(_check_states(next_states, "next_states")[:, 0])


# ---------------------------------------------------------------- mountain car
@dataclass(frozen=True)
class MountainCarParams:
    """Physical constants and state box of the mountain car, book §4.5.2.

    Attributes
    ----------
    mass:
        Car mass ``w`` [kg].
    friction:
        Friction coefficient ``k`` [1/s].
    gravity:
        Gravitational acceleration [m/s^2], the ``9.8`` of the equation.
    dt:
        Time step ``Delta t`` [s].
    forces:
        The discrete action set [N]; action index ``i`` applies ``forces[i]``.
    x_min, x_max, v_min, v_max:
        The state box the book gives: ``x`` in ``[-1.2, 0.5]``, ``xdot`` in ``[-1.5, 1.5]``.
    goal:
        Position from which the reward is ``1`` (the top of the right hill).
    """

    mass: float = 0.2
    friction: float = 0.3
    gravity: float = 9.8
    dt: float = 0.1
    forces: tuple[float, ...] = (0.2, -0.2, 0.0)
    x_min: float = -1.2
    x_max: float = 0.5
    v_min: float = -1.5
    v_max: float = 1.5
    goal: float = 0.5

    def __post_init__(self) -> None:
        _check_positive("MountainCarParams", mass=self.mass, gravity=self.gravity, dt=self.dt)
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise ValueError(f"MountainCarParams.friction must be >= 0, got {self.friction}")
        for lo, hi in (("x_min", "x_max"), ("v_min", "v_max")):
            a, b = getattr(self, lo), getattr(self, hi)
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise ValueError(f"MountainCarParams needs finite {lo} < {hi}, got {a}, {b}")
        object.__setattr__(self, "forces", _check_force_set("MountainCarParams", self.forces))


def mountain_car_step(
    states: np.ndarray, forces: np.ndarray, params: MountainCarParams = MountainCarParams()
) -> np.ndarray:
    """One step of the mountain car, book §4.5.2, vectorised over a batch::

        xdot' = xdot + dt * (-g w cos(3 x) + a / w - k xdot)
        x'    = x + dt * xdot'

    This is the book's expression as printed. For a track of height ``sin(3x)`` one would
    expect a gravity term without the mass ``w`` (``-g cos(3x)`` up to a constant); with the
    mass it has amplitude ``9.8 * 0.2 = 1.96`` against an engine term ``a / w`` of at most
    ``1``, which is what makes the engine too weak to climb directly, as the book says.

    Bounds (the book gives the box but not how it is enforced; this follows the classic
    task): the new velocity is clipped to ``[v_min, v_max]`` before the position update, the
    new position is clipped to ``[x_min, x_max]``, and a car that reaches the left wall
    ``x_min`` while moving left stops there (velocity set to 0). At the right end
    ``x_max = goal`` the position is held and the velocity kept, so a car that keeps moving
    right stays at the goal; the task does not terminate.

    Parameters
    ----------
    states:
        ``(M, 2)`` states ``(x, xdot)`` [m, m/s].
    forces:
        ``(M,)`` forces ``a`` [N] (``(M, 1)`` or a scalar are accepted too).
    params:
        The physical constants and state box.

    Returns
    -------
    numpy.ndarray
        ``(M, 2)`` next states, inside the box.

    Raises
    ------
    ValueError
        If ``states`` is not ``(M, 2)``, ``forces`` does not match, or either is not finite.
    """
    s = _check_states(states)
    a = _check_forces(forces, s.shape[0])
    x, v = s[:, 0], s[:, 1]
    accel = -params.gravity * params.mass * np.cos(3.0 * x) + a / params.mass - params.friction * v
    v_next = np.clip(v + accel * params.dt, params.v_min, params.v_max)
    x_next = x + v_next * params.dt
    at_left_wall = (x_next <= params.x_min) & (v_next < 0.0)
    v_next = np.where(at_left_wall, 0.0, v_next)
    x_next = np.clip(x_next, params.x_min, params.x_max)
    return np.stack([x_next, v_next], axis=1)


def mountain_car_reward(
    next_states: np.ndarray, params: MountainCarParams = MountainCarParams()
) -> np.ndarray:
    """``R(s, a, s') = 1`` if ``x' >= goal`` else ``-0.01``, book §4.5.2; ``(M,)``."""
    x = _check_states(next_states, "next_states")[:, 0]
    return np.where(x >= params.goal, 1.0, -0.01)


# ---------------------------------------------------------------- environments
class _BookTask:
    """Shared rollout machinery: subclasses supply the dynamics, reward and start states."""

    state_dim = 2
    book_sigma: float
    _low: np.ndarray
    _high: np.ndarray

    def __init__(
        self, params, initial: InitialStates = None, continuous: bool = False, gamma: float = 0.95
    ) -> None:
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        self.params = params
        self.continuous = bool(continuous)
        self.gamma = float(gamma)
        self._forces = np.asarray(params.forces, dtype=float)
        if initial is None or callable(initial):
            self.initial = initial
        else:
            self.initial = _check_states(np.reshape(initial, (1, -1)), "initial")[0].copy()

    # -- to be provided by subclasses
    def dynamics(self, states: np.ndarray, forces: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def reward(self, states, actions, next_states: np.ndarray) -> np.ndarray:
        """``r(s, a, s')`` of a batch; the book's tasks read ``s'`` only."""
        raise NotImplementedError

    def book_kernel_centers(self) -> np.ndarray:
        raise NotImplementedError

    # -- action space
    @property
    def n_actions(self) -> int | None:
        """Size of the discrete action set; ``None`` in continuous mode."""
        return None if self.continuous else len(self._forces)

    @property
    def action_dim(self) -> int:
        return 1

    def forces_of(self, actions: np.ndarray) -> np.ndarray:
        """Forces ``(M,)`` of a batch of actions: ``forces[i]`` for index ``i``, or the action."""
        a = np.asarray(actions)
        if self.continuous:
            if a.ndim == 2 and a.shape[1] == 1:
                a = a[:, 0]
            if a.ndim != 1:
                raise ValueError(f"actions has shape {np.shape(actions)}, expected (M, 1)")
            return np.asarray(a, dtype=float)
        if a.ndim == 2 and a.shape[1] == 1:
            a = a[:, 0]
        if a.ndim != 1 or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(
                f"actions has shape {np.shape(actions)} and dtype {a.dtype}, "
                "expected integer action indices of shape (M,)"
            )
        if a.size and (a.min() < 0 or a.max() >= len(self._forces)):
            raise ValueError(
                f"action index out of range: got values in [{a.min()}, {a.max()}], "
                f"expected [0, {len(self._forces)})"
            )
        return self._forces[a]

    def step(self, states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(next_states (M, 2), rewards (M,))`` for a batch of states and actions."""
        s = _check_states(states)
        f = self.forces_of(actions)
        if f.shape != (s.shape[0],):
            raise ValueError(f"actions has {f.shape[0]} rows, expected {s.shape[0]} like states")
        s_next = self.dynamics(s, f)
        return s_next, self.reward(s, actions, s_next)

    # -- start states
    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 2)`` start states: ``initial`` if set, else uniform on the book's box."""
        check_rng(rng)
        if isinstance(self.initial, np.ndarray):
            return np.tile(self.initial, (n, 1))
        if callable(self.initial):
            s = _check_states(self.initial(n, rng), "initial(n, rng)")
            if s.shape[0] != n:
                raise ValueError(f"initial(n, rng) returned {s.shape[0]} states, expected {n}")
            return s
        return rng.uniform(self._low, self._high, size=(n, 2))

    # -- features
    def book_state_features(self) -> GaussianKernel:
        """The book's Gaussian kernels over states (for continuous-action policies)."""
        return GaussianKernel(self.book_kernel_centers(), self.book_sigma)

    def book_features(self) -> StateActionCopy:
        """The book's state-action basis: its Gaussian kernels copied over the 3 actions.

        The book numbers the basis action-major (``phi_{p(i-1)+j}``, action ``i``, centre
        ``j``); :class:`StateActionCopy` interleaves (zero-based column ``j m + i``). The two
        are the same functions in a different column order.
        """
        return StateActionCopy(self.book_state_features(), len(self._forces))

    # -- rollouts
    def rollout(
        self,
        policy,
        n_episodes: int,
        horizon: int,
        rng: np.random.Generator,
        *,
        initial_states: np.ndarray | None = None,
        param_sampler=None,
    ) -> Episodes:
        """Run ``n_episodes`` episodes of ``horizon`` steps at once.

        The loop runs over time only; each step samples all episodes' actions in one
        ``policy.sample`` call. ``logp_behavior`` holds ``policy.log_prob`` of each taken
        action (``0`` for a greedy policy's own choices) and is ``None`` for policies without
        a density (``log_prob`` missing or raising ``NotImplementedError``).

        Parameters
        ----------
        policy:
            Any object with ``sample(states, rng)``: a discrete policy over ``n_actions``
            actions, or in continuous mode one returning forces ``(M, 1)``.
        n_episodes, horizon:
            ``N >= 1`` and ``T >= 1``.
        rng:
            The generator drawing start states and actions.
        initial_states:
            Optional ``(N, 2)`` start states, overriding :meth:`sample_initial_states`.
        param_sampler:
            Optional :class:`~statrl_drake.rollout.Sampler` of one parameter vector per
            episode (drawn after the start states), for a policy with
            ``sample_with_params``; stored in ``policy_params``.
        """
        check_rng(rng)
        n, t_max = _check_count("n_episodes", n_episodes), _check_count("horizon", horizon)
        self._check_policy(policy)
        if initial_states is None:
            s0 = self.sample_initial_states(n, rng)
        else:
            s0 = _check_states(initial_states, "initial_states")
            if s0.shape[0] != n:
                raise ValueError(
                    f"initial_states has shape {s0.shape}, expected ({n}, 2) for n_episodes={n}"
                )
        states = np.empty((n, t_max + 1, 2))
        states[:, 0] = s0
        actions = np.empty((n, t_max, 1), dtype=float if self.continuous else np.int64)
        rewards = np.empty((n, t_max))
        thetas = episode_params(policy, param_sampler, n, rng)
        log_prob = getattr(policy, "log_prob", None) if thetas is None else None
        logp = np.empty((n, t_max)) if log_prob is not None else None
        for t in range(t_max):
            s = states[:, t]
            if thetas is None:
                a = np.asarray(policy.sample(s, rng))
            else:
                a = np.asarray(policy.sample_with_params(s, thetas))
            forces = self.forces_of(a)
            if forces.shape != (n,):
                raise ValueError(f"policy.sample returned shape {a.shape}, expected ({n}, ...)")
            actions[:, t, 0] = forces if self.continuous else a.reshape(n)
            if logp is not None:
                try:
                    logp[:, t] = log_prob(s, a)
                except NotImplementedError:
                    logp = None
            states[:, t + 1] = self.dynamics(s, forces)
            rewards[:, t] = self.reward(s, a, states[:, t + 1])
        return Episodes(
            states, actions, rewards, n_actions=self.n_actions, logp_behavior=logp,
            policy_params=thetas,
        )  # fmt: skip

    def _check_policy(self, policy) -> None:
        if not callable(getattr(policy, "sample", None)):
            raise TypeError(f"policy must have a sample(states, rng) method, got {policy!r}")
        discrete = getattr(policy, "discrete", None)
        if discrete is not None and bool(discrete) == self.continuous:
            want = "continuous" if self.continuous else "discrete"
            raise ValueError(
                f"{type(self).__name__}(continuous={self.continuous}) needs a {want} policy, "
                f"got {type(policy).__name__}"
            )
        m = getattr(policy, "n_actions", None)
        if not self.continuous and m is not None and m != len(self._forces):
            raise ValueError(f"policy has n_actions={m}, expected {len(self._forces)}")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r}, continuous={self.continuous})"


def _check_count(name: str, value: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value}")
    return int(value)


class BookPendulum(_BookTask):
    """Swing-up inverted pendulum on a cart, book §4.5.1 (the SRPI experiment, Fig. 4.7).

    **Observation.** ``(phi, phidot)``: pole angle [rad] in ``[0, 2 pi)``, ``phi = 0``
    upright, and angular velocity [rad/s], unbounded (see :func:`pendulum_step`).

    **Action.** Index ``i`` in ``{0, 1, 2}`` applies ``params.forces[i]`` = +50, -50, 0 N to
    the cart. The force alone cannot lift the pole; it has to be swung up. With
    ``continuous=True`` an action ``(1,)`` is the force itself, unclipped.

    **Dynamics.** :func:`pendulum_step`: the book's difference equation, ``dt = 0.1`` s,
    ``W = 8``, ``w = 2`` kg, ``d = l = 0.5`` m. The cart position is not part of the state.

    **Reward.** ``cos(phi')`` of the next state (:func:`pendulum_reward`), in ``[-1, 1]``.

    **Start state.** Uniform, as the book says: ``phi ~ U[0, 2 pi)``, ``phidot ~ U[-pi, pi]``
    (the ranges it gives for the state). ``initial`` may instead be a fixed ``(2,)`` state or
    a callable ``(n, rng) -> (n, 2)``.

    **Episode end.** None: every episode runs the full horizon (the book uses ``T = 100``).
    Discount ``gamma = 0.95``.

    **Features.** :meth:`book_features`: Gaussian kernels with ``sigma = pi`` centred on
    ``{0, 2pi/3, 4pi/3, 2pi} x {-3pi, -pi, pi, 3pi}``, copied over the 3 actions. The book
    calls these "forty-eight" kernels, i.e. 16 centres x 3 actions, while its formula indexes
    ``phi_1..phi_16`` and its last centre ``c_12``; the grid has 16 centres. Distances are
    Euclidean on the wrapped angle, so the kernels at ``0`` and ``2 pi`` cover the seam.

    **Source.** Sugiyama, *Statistical Reinforcement Learning* (2015), §4.5.1. The equation
    has the form of the cart-pole model used for LSPI's pendulum (Lagoudakis & Parr, 2003)
    with the force term's sign flipped, which only relabels the symmetric actions.
    """

    book_sigma = math.pi
    _low = np.array([0.0, -math.pi])
    _high = np.array([TWO_PI, math.pi])

    def __init__(
        self,
        params: PendulumParams = PendulumParams(),
        initial: InitialStates = None,
        continuous: bool = False,
        gamma: float = 0.95,
    ) -> None:
        super().__init__(params, initial, continuous, gamma)

    def dynamics(self, states: np.ndarray, forces: np.ndarray) -> np.ndarray:
        return pendulum_step(states, forces, self.params)

    def reward(self, states, actions, next_states: np.ndarray) -> np.ndarray:
        return pendulum_reward(next_states)

    def book_kernel_centers(self) -> np.ndarray:
        """The 16 centres, ``phi``-major as the book lists them: ``(0, -3pi), (0, -pi), ...``."""
        return gaussian_grid_centers(
            [0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0, TWO_PI],
            [-3.0 * math.pi, -math.pi, math.pi, 3.0 * math.pi],
        )


class BookMountainCar(_BookTask):
    """Mountain car, book §4.5.2 (the SRPI experiment, Fig. 4.11).

    **Observation.** ``(x, xdot)``: position [m] in ``[-1.2, 0.5]`` and velocity [m/s] in
    ``[-1.5, 1.5]``, on a track whose height is ``sin(3x)`` (valley bottom at
    ``x = -pi/6``).

    **Action.** Index ``i`` in ``{0, 1, 2}`` applies ``params.forces[i]`` = +0.2, -0.2, 0 N.
    The engine is too weak to climb the right hill from rest; the car has to rock back and
    forth. With ``continuous=True`` an action ``(1,)`` is the force itself, unclipped (the
    velocity box still bounds the state).

    **Dynamics.** :func:`mountain_car_step`: the book's difference equation (``w = 0.2`` kg,
    ``k = 0.3``, ``dt = 0.1`` s) with the classic task's handling of the box.

    **Reward.** ``1`` if ``x' >= 0.5`` else ``-0.01`` (:func:`mountain_car_reward`).

    **Start state.** Uniform over the box. The book runs this task with "the same
    experimental setup" as the pendulum, whose initial density is uniform, and gives no other.
    ``initial`` may instead be a fixed ``(2,)`` state or a callable ``(n, rng) -> (n, 2)``.

    **Episode end.** None: reaching the goal does not end the episode; a car held at
    ``x = 0.5`` with positive velocity keeps collecting reward 1. The book uses ``T = 100``
    and ``gamma = 0.95``.

    **Features.** :meth:`book_features`: Gaussian kernels with ``sigma = 1`` centred on
    ``{-1.2, 0.35, 0.5} x {-1.5, -0.5, 0.5, 1.5}`` (12 centres), copied over the 3 actions;
    the book's "36 kernels" counts 12 centres x 3 actions.

    **Source.** Sugiyama, *Statistical Reinforcement Learning* (2015), §4.5.2; the box
    handling follows Sutton & Barto's mountain car.
    """

    book_sigma = 1.0

    def __init__(
        self,
        params: MountainCarParams = MountainCarParams(),
        initial: InitialStates = None,
        continuous: bool = False,
        gamma: float = 0.95,
    ) -> None:
        super().__init__(params, initial, continuous, gamma)
        self._low = np.array([params.x_min, params.v_min])
        self._high = np.array([params.x_max, params.v_max])

    def dynamics(self, states: np.ndarray, forces: np.ndarray) -> np.ndarray:
        return mountain_car_step(states, forces, self.params)

    def reward(self, states, actions, next_states: np.ndarray) -> np.ndarray:
        return mountain_car_reward(next_states, self.params)

    def book_kernel_centers(self) -> np.ndarray:
        """The 12 centres, ``x``-major: ``(-1.2, -1.5), (-1.2, -0.5), ...``."""
        return gaussian_grid_centers([-1.2, 0.35, 0.5], [-1.5, -0.5, 0.5, 1.5])
