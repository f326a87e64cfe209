"""Rewards of the Drake tasks: functions of a transition ``(s, a, s')``, vectorised.

A reward function maps the quantities of each transition to the rewards
``r_t = r(s_t, a_t, s_{t+1})``. It gets a :class:`StepData` whose arrays share any leading
batch shape (``(N, T)`` for a rollout's logs, ``(n,)`` for a batch of model transitions,
``(1,)`` for one Gymnasium step) and returns rewards of that shape. Scenario files name a
reward by its registry key (``reward.name``) and pass ``reward.params`` as keyword arguments.

The same function is evaluated two ways. The rollout engine fills :class:`StepData` from the
plant states it logged (every joint of the plant); :meth:`DrakeEnv.reward
<statrl_drake.drake.env.DrakeEnv.reward>` fills it from observations alone, as a learned
transition model needs it: a joint's position or velocity is then known only if the
observation holds it (or the joint is welded by ``plant.fixed_joints``, a constant). Reading
one that is not raises :class:`MissingObservation`, which the env turns into a
:class:`~statrl_drake.drake.scenario.ScenarioError` at load naming the entry to add to the
scenario's ``observation``. A reward that needs more than joints (a free ball's flight, say)
is registered with ``observable=False``: its task computes it from the plant state and it
cannot be used on a learned model.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from statrl_drake.envs.classic import MountainCarParams, mountain_car_reward

__all__ = [
    "StepData",
    "JointValues",
    "MissingObservation",
    "UnobservedCommands",
    "REWARDS",
    "OBSERVABLE",
    "register_reward",
    "get_reward",
    "cos_angle",
    "quadratic",
    "mountain_car_goal",
    "acrobot_end_effector_height",
    "acrobot_height_reward",
    "acrobot_height",
]


class MissingObservation(LookupError):
    """A reward read a plant quantity that the observation does not hold.

    Attributes
    ----------
    joint, quantity:
        The joint and ``"position"``, ``"velocity"`` or ``"command"`` that was read.
    """

    def __init__(self, joint: str, quantity: str, hint: str = "") -> None:
        self.joint, self.quantity = joint, quantity
        what = f"the {quantity} of joint {joint!r}" if joint else f"the {quantity}"
        super().__init__(f"the reward reads {what}, which the observation does not hold{hint}")


class JointValues(Mapping):
    """Joint name -> values ``S``: what a :class:`StepData` knows of one quantity.

    ``known`` maps the joints whose values are known; reading a joint of ``plant_joints``
    that is not known raises :class:`MissingObservation` (not ``KeyError``, so ``get`` with
    a default does not hide it); any other name is a ``KeyError``. Iteration and ``len`` go
    over the known joints.
    """

    def __init__(self, known: Mapping[str, np.ndarray], quantity: str, plant_joints=()) -> None:
        self._known = dict(known)
        self._quantity = quantity
        self._plant = frozenset(plant_joints)

    def __getitem__(self, joint: str) -> np.ndarray:
        try:
            return self._known[joint]
        except KeyError:
            if joint in self._plant:
                raise MissingObservation(joint, self._quantity) from None
            raise

    def __iter__(self) -> Iterator[str]:
        return iter(self._known)

    def __len__(self) -> int:
        return len(self._known)

    def __contains__(self, joint: object) -> bool:
        return joint in self._known


class UnobservedCommands:
    """The ``commands`` of a :class:`StepData` built from observations when the recorded
    action does not determine the command (a discrete action set with ``noise_std``: the
    noise is drawn after the choice and not recorded). Any use raises
    :class:`MissingObservation`."""

    def _fail(self, *args, **kwargs):
        raise MissingObservation(
            "", "command", " (the discrete action's noise_std is not part of the action)"
        )

    __array__ = __array_ufunc__ = __getitem__ = __len__ = __iter__ = _fail
    __add__ = __radd__ = __sub__ = __rsub__ = __mul__ = __rmul__ = __truediv__ = _fail
    __rtruediv__ = __pow__ = __neg__ = __abs__ = _fail

    @property
    def shape(self):
        self._fail()


@dataclass(frozen=True)
class StepData:
    """What a reward may depend on: one transition ``(s_t, a_t, s_{t+1})``, batch shape ``S``.

    Attributes
    ----------
    observations:
        ``S + (ds,)`` next observations ``s_{t+1}``.
    positions, velocities:
        Next joint positions [rad or m] and velocities by joint name, each of shape ``S``
        (:class:`JointValues`; welded joints have their fixed position and zero velocity).
    commands:
        ``S + (da,)`` actuator commands of the transition: the command vector of a discrete
        action, the clipped action of a box. With actuator noise (the plant's disturbance)
        the policy's clipped action, not the disturbed command.
    previous_observations:
        ``S + (ds,)`` the observations ``s_t`` at the decision instant.
    previous_positions, previous_velocities:
        Joint positions and velocities at the decision instant, like ``positions``.
    actions:
        ``S`` action indices (discrete) or ``S + (da,)`` actions as recorded.
    command_joints:
        The actuated joint of each command entry, in action order.
    command_kp, command_kd:
        ``(da,)`` PD gains of those joints (0 for a joint driven by force or torque).
    """

    observations: np.ndarray
    positions: Mapping[str, np.ndarray]
    velocities: Mapping[str, np.ndarray]
    commands: np.ndarray
    previous_observations: np.ndarray
    previous_positions: Mapping[str, np.ndarray]
    previous_velocities: Mapping[str, np.ndarray]
    actions: np.ndarray
    command_joints: tuple[str, ...]
    command_kp: np.ndarray
    command_kd: np.ndarray


RewardFn = Callable[..., np.ndarray]
REWARDS: dict[str, RewardFn] = {}
OBSERVABLE: dict[str, bool] = {}
"""Reward name -> whether it can be computed from observations (see the module docstring)."""


def register_reward(name: str, *, observable: bool = True) -> Callable[[RewardFn], RewardFn]:
    """Decorator adding a reward function to :data:`REWARDS` under ``name``.

    ``observable=False`` marks a reward that needs plant quantities no observation entry
    can hold (its task overrides ``compute_rewards``); such a task has no reward on
    observations, so it cannot be learned with a transition model.
    """

    def decorate(fn: RewardFn) -> RewardFn:
        REWARDS[name] = fn
        OBSERVABLE[name] = bool(observable)
        return fn

    return decorate


def get_reward(name: str, params: Mapping[str, float]) -> Callable[[StepData], np.ndarray]:
    """The registered reward ``name`` with its parameters bound; unknown names raise."""
    if name not in REWARDS:
        raise ValueError(f"unknown reward {name!r}; registered: {sorted(REWARDS)}")
    fn = REWARDS[name]
    bound = dict(params)

    def reward(data: StepData) -> np.ndarray:
        return fn(data, **bound)

    reward.__name__ = name
    return reward


@register_reward("cos_angle")
def cos_angle(
    data: StepData, observation_index: float = 0, offset: float = 0.0, shift: float = 0.0
) -> np.ndarray:
    """``cos(phi' - offset) + shift`` of the observed angle [rad] at ``observation_index``:
    the pendulum's §4.5.1 (``offset = 0``: 1 at ``phi = 0``); ``offset = pi`` rewards the
    angle ``pi`` (upright, for a pendulum whose zero hangs down); ``shift = 1`` makes the
    reward non-negative, as RWR's EM bound needs (§8.1)."""
    phi = data.observations[..., int(observation_index)]
    r = np.cos(phi - offset) if offset else np.cos(phi)
    return r + shift if shift else r


def _indexed(params: Mapping[str, float], prefix: str, size: int, where: str) -> dict[int, float]:
    out = {}
    for key, value in params.items():
        if not key.startswith(prefix):
            continue
        tail = key[len(prefix) :]
        if not tail.isdigit() or int(tail) >= size:
            raise ValueError(f"{where}: {key!r}: expected {prefix}<k> with k an index below {size}")
        if not np.isfinite(value):
            raise ValueError(f"{where}: {key!r} must be finite, got {value}")
        out[int(tail)] = float(value)
    return out


@register_reward("quadratic")
def quadratic(data: StepData, **params: float) -> np.ndarray:
    """``-sum_k w_k (s'_k - c_k)^2 - sum_j u_j a_j^2``: a weighted squared distance of the
    next observation to a target, plus an action cost; the generic reward of a task of
    one's own.

    Parameters are given per entry: ``weight_<k>`` and ``target_<k>`` for observation entry
    ``k`` (weight 0 and target 0 where not given), ``action_weight_<j>`` for actuator ``j``
    (the command of the transition: a box action clipped, a discrete action's vector).
    E.g. ``{weight_0: 1.0, target_0: 3.14159, weight_1: 0.1}``.
    """
    ds = data.observations.shape[-1]
    da = len(data.command_joints)
    known = ("weight_", "target_", "action_weight_")
    unknown = [k for k in params if not k.startswith(known)]
    if unknown:
        raise ValueError(f"quadratic: unknown parameters {unknown}; expected {known} + index")
    action = {k: v for k, v in params.items() if k.startswith("action_weight_")}
    state = {k: v for k, v in params.items() if k not in action}
    weights = _indexed(state, "weight_", ds, "quadratic")
    targets = _indexed(state, "target_", ds, "quadratic")
    costs = _indexed(action, "action_weight_", da, "quadratic")
    r = np.zeros(data.observations.shape[:-1])
    for k, w in weights.items():
        r = r - w * (data.observations[..., k] - targets.get(k, 0.0)) ** 2
    if costs:
        commands = data.commands
        for j, u in costs.items():
            r = r - u * commands[..., j] ** 2
    return r


@register_reward("mountain_car_goal")
def mountain_car_goal(
    data: StepData, goal: float = 0.5, observation_index: float = 0
) -> np.ndarray:
    """``1`` if ``x' >= goal`` else ``-0.01`` (§4.5.2), via ``classic.mountain_car_reward``."""
    x = data.observations[..., int(observation_index)]
    params = MountainCarParams(goal=goal)
    flat = np.stack([x.reshape(-1), np.zeros(x.size)], axis=1)
    return mountain_car_reward(flat, params).reshape(x.shape)


def acrobot_end_effector_height(
    theta1: np.ndarray,
    theta2: np.ndarray,
    bar_height: float = 1.2,
    link1: float = 0.3,
    link2: float = 0.35,
) -> np.ndarray:
    """Height ``y`` of the end-effector centre, angles 0 hanging down (§6.3).

    ``y = bar - l1 cos(theta1) - l2 cos(theta1 + theta2)``; with the book's dimensions
    ``l1 = 0.3`` (shoulder to elbow) and ``l2 = 0.35`` (elbow to the end-effector centre: a
    0.3 m link plus the 0.05 m radius of the end effector), ``y`` spans the book's
    ``[0.55, 1.85]``.
    """
    return bar_height - link1 * np.cos(theta1) - link2 * np.cos(theta1 + theta2)


def acrobot_height_reward(y: np.ndarray) -> np.ndarray:
    """The piecewise reward of §6.3 in the end-effector height ``y``.

    ``10`` above 1.75, ``exp(-(y - 1.85)^2 / (2 * 0.2^2))`` on ``(1.5, 1.75]``, ``0.001``
    below.
    """
    y = np.asarray(y, dtype=float)
    middle = np.exp(-((y - 1.85) ** 2) / (2.0 * 0.2**2))
    return np.where(y > 1.75, 10.0, np.where(y > 1.5, middle, 0.001))


@register_reward("acrobot_height")
def acrobot_height(
    data: StepData,
    bar_height: float = 1.2,
    link1: float = 0.3,
    link2: float = 0.35,
    theta1_index: float = 0,
    theta2_index: float = 1,
) -> np.ndarray:
    """§6.3's reward of the end-effector height computed from the observed joint angles."""
    obs = data.observations
    y = acrobot_end_effector_height(
        obs[..., int(theta1_index)], obs[..., int(theta2_index)], bar_height, link1, link2
    )
    return acrobot_height_reward(y)
