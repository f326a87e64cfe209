"""LeafSystems that put the book's policies and tasks inside Drake diagrams.

- :class:`Observer`: the scenario's observation map (selection, units, angle wrapping) as a
  vectorised numpy function of plant states; :class:`ObservationSystem` is the same map as
  a Drake system with a cached output port.
- :class:`PolicySystem`: any policy of :mod:`statrl_drake.policies`, acting on a periodic
  event at the control period. Its parameters live in a Drake numeric parameter, the
  chosen actuator command in discrete state (exposed by a state output port, so the physics
  loop reads it without calling Python).
- :class:`MountainCarSystem`: the book's mountain-car difference equation (§4.5.2) as a
  discrete-time system.
- :class:`ActionToCommand`: a Gymnasium action (index or vector) to the actuator command.
- :func:`add_actuation`: the actuator map, including joint PD controllers, built from
  Drake's own MatrixGain and Adder so that no Python runs at the physics rate.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import Adder, ConstantVectorSource, MatrixGain

from statrl_drake.envs.classic import MountainCarParams, mountain_car_step

__all__ = [
    "SimulationDiverged",
    "Observer",
    "ObservationSystem",
    "PolicySystem",
    "MountainCarSystem",
    "ActionToCommand",
    "ActuationLayout",
    "add_actuation",
]

TWO_PI = 2.0 * math.pi


class SimulationDiverged(RuntimeError):
    """The simulated state became NaN or infinite."""


# ----------------------------------------------------------------- observation
@dataclass(frozen=True)
class Observer:
    """Observation map ``o = wrap(scale * x[index])`` over full states ``x = [q; v]``.

    Attributes
    ----------
    index:
        ``(ds,)`` indices into the state vector.
    scale:
        ``(ds,)`` unit conversion factors (``180/pi`` for degrees).
    wrap:
        ``(ds,)`` per entry: ``"none"``, ``"zero_to_two_pi"`` or ``"minus_pi_to_pi"``
        (applied in radians, before scaling).
    limits:
        Optional ``(ds, 2)`` known ``[low, high]`` of each entry (``+-inf`` if unknown);
        only reported by :meth:`bounds`, never enforced.
    """

    index: np.ndarray
    scale: np.ndarray
    wrap: tuple[str, ...]
    limits: np.ndarray | None = None

    @property
    def size(self) -> int:
        return int(self.index.shape[0])

    def __call__(self, states: np.ndarray) -> np.ndarray:
        """Observations ``(..., ds)`` of states ``(..., nx)``, vectorised."""
        x = np.asarray(states, dtype=float)[..., self.index]
        out = np.array(x, copy=True)
        for k, mode in enumerate(self.wrap):
            if mode == "zero_to_two_pi":
                w = np.mod(out[..., k], TWO_PI)
                # mod of a tiny negative number rounds to exactly 2 pi: keep [0, 2 pi).
                out[..., k] = np.where(w >= TWO_PI, 0.0, w)
            elif mode == "minus_pi_to_pi":
                out[..., k] = np.mod(out[..., k] + math.pi, TWO_PI) - math.pi
        return out * self.scale

    def one(self, state: np.ndarray) -> np.ndarray:
        """The observation ``(ds,)`` of one state ``(nx,)``: the per-decision fast path.

        Same values as ``self(state)``; plain float arithmetic, because numpy's per-call
        cost dominates on a handful of numbers.
        """
        return self.one_checked(state)[0]

    def one_checked(self, state: np.ndarray) -> tuple[np.ndarray, bool]:
        """:meth:`one` and whether every entry is finite (checked on the plain floats)."""
        values = state[self.index].tolist()
        for k, mode in enumerate(self.wrap):
            if mode == "zero_to_two_pi":
                w = values[k] % TWO_PI
                values[k] = 0.0 if w >= TWO_PI else w
            elif mode == "minus_pi_to_pi":
                values[k] = (values[k] + math.pi) % TWO_PI - math.pi
        # A finite sum means finite entries (NaN and inf propagate); a non-finite sum of
        # finite entries (an overflow) is told apart by the exact test.
        finite = math.isfinite(sum(values)) or all(map(math.isfinite, values))
        out = np.array(values)
        if self._scaled:
            out *= self.scale
        return out, finite

    def __post_init__(self) -> None:
        object.__setattr__(self, "_scaled", bool(np.any(np.asarray(self.scale) != 1.0)))

    def wrap_observations(self, observations: np.ndarray) -> np.ndarray:
        """Observations ``(..., ds)`` with each wrapped angle brought back into its range
        (in the observation's units): where a learned model's draw of an angle goes."""
        out = np.array(observations, dtype=float, copy=True)
        for k, mode in enumerate(self.wrap):
            period = TWO_PI * self.scale[k]
            if mode == "zero_to_two_pi":
                w = np.mod(out[..., k], period)
                out[..., k] = np.where(w >= period, 0.0, w)
            elif mode == "minus_pi_to_pi":
                half = 0.5 * period
                out[..., k] = np.mod(out[..., k] + half, period) - half
        return out

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Known bounds of each entry (wrapped angles), ``+-inf`` elsewhere."""
        low = np.full(self.size, -np.inf)
        high = np.full(self.size, np.inf)
        if self.limits is not None:
            low, high = self.limits[:, 0].copy(), self.limits[:, 1].copy()
        for k, mode in enumerate(self.wrap):
            if mode == "zero_to_two_pi":
                low[k], high[k] = 0.0, TWO_PI * self.scale[k]
            elif mode == "minus_pi_to_pi":
                low[k], high[k] = -math.pi * self.scale[k], math.pi * self.scale[k]
        return low, high


class ObservationSystem(LeafSystem):
    """Input ``state`` (``[q; v]``), output ``observation`` = :class:`Observer` of it.

    The output is cached on the input alone, so it is computed only when someone reads it
    (the policy, at the control period) and never by the physics loop.
    """

    def __init__(self, observer: Observer, state_size: int) -> None:
        super().__init__()
        self._observer = observer
        self._state = self.DeclareVectorInputPort("state", state_size)
        self.DeclareVectorOutputPort(
            "observation",
            observer.size,
            self._calc_observation,
            prerequisites_of_calc={self.input_port_ticket(self._state.get_index())},
        )

    def _calc_observation(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._observer(self._state.Eval(context)))


# ---------------------------------------------------------------------- policy
class PolicySystem(LeafSystem):
    """A policy of :mod:`statrl_drake.policies` as a Drake LeafSystem.

    Every ``control_period`` seconds (a periodic unrestricted update at times ``k * period``,
    which Drake applies before any discrete update of the same instant, so that a discrete
    plant's step from ``k * period`` already uses decision ``k``) the system reads the
    ``observation`` input, draws an action from the policy with its numpy Generator, turns it
    into an actuator command (the ``action_values`` row of a discrete action, or a box action
    plus noise, clipped to the box), and holds the command in discrete state until the next
    update. The ``command`` output is that state, read by
    the plant at every physics step without calling Python.

    The policy parameters live in numeric parameter 0 of the context, so a new parameter
    vector is ``set_params(context, theta)``, not a new diagram. Drake does not reseed Python
    systems: whoever resets an episode sets :attr:`rng` (the engine does, per episode).

    The system also keeps, in Python, a record of the current episode's decisions
    (:meth:`record`): the observations it acted on, the raw policy actions, and the
    commands. :meth:`clear_record` empties it.

    Parameters
    ----------
    policy:
        Any object with ``params``, ``n_params`` and ``sample(states, rng)``; a discrete
        policy (``discrete = True``) must have ``n_actions == len(action_values)``. It is
        copied, so the caller's object is never modified.
    observation_size:
        Size ``ds`` of the observation input.
    control_period:
        Seconds between decisions.
    action_values:
        ``(m, da)`` actuator command of each discrete action, or ``None`` for a box.
    box_low, box_high:
        ``(da,)`` bounds of a box action space (the command is clipped into them).
    noise_std:
        ``(da,)`` standard deviation of Gaussian noise added to every command (recorded as
        part of the action).
    actuator_noise:
        ``(weights, means, stds)`` of a Gaussian mixture, each ``(m,)``: at every decision
        one independent draw per actuator is added to the command after the action (box
        actions: clipped into the box) has been recorded, so the noise belongs to the plant
        and the recorded action is what the policy chose (Sugiyama 2015 §10.3.2).
    action_dim:
        ``da`` for a box action space (taken from ``action_values`` otherwise).
    observer:
        If given, the input port is ``state`` (the plant's ``[q; v]``, of size
        ``state_size``) and the observation is computed here with ``observer.one``: the
        rollout engine's wiring, which spares a Python output-port evaluation per decision.
        Without it the input is the ``observation`` itself.
    state_size:
        Size of the ``state`` input when ``observer`` is given.
    update:
        The kind of the periodic decision event. ``"unrestricted"`` (default): Drake applies
        it before the discrete updates of the same instant, so a discrete plant whose step
        starts at ``k * period`` already uses decision ``k``. ``"discrete"``: the same
        decisions for a plant without discrete updates at the control instants (a
        continuous plant, or the mountain car, which steps half a period later), and
        cheaper: Drake then knows that only the command changed.
    """

    def __init__(
        self,
        policy,
        observation_size: int,
        control_period: float,
        action_values: np.ndarray | None = None,
        box_low: np.ndarray | None = None,
        box_high: np.ndarray | None = None,
        noise_std: np.ndarray | None = None,
        action_dim: int | None = None,
        observer: Observer | None = None,
        state_size: int | None = None,
        actuator_noise: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        update: str = "unrestricted",
    ) -> None:
        super().__init__()
        if update not in ("unrestricted", "discrete"):
            raise ValueError(f"update must be 'unrestricted' or 'discrete', got {update!r}")
        self.update = update
        if not (math.isfinite(control_period) and control_period > 0):
            raise ValueError(f"control_period must be positive, got {control_period}")
        if action_values is not None:
            values = np.atleast_2d(np.asarray(action_values, dtype=float))
            self._values: np.ndarray | None = values
            self._commands = tuple(row.copy() for row in values)
            da = values.shape[1]
        else:
            if action_dim is None:
                raise ValueError("a box action space needs action_dim")
            self._values = None
            da = int(action_dim)
        self.action_dim = da
        self.observation_size = int(observation_size)
        self.control_period = float(control_period)
        self._low = None if box_low is None else np.asarray(box_low, dtype=float)
        self._high = None if box_high is None else np.asarray(box_high, dtype=float)
        self._noise = np.zeros(da) if noise_std is None else np.asarray(noise_std, dtype=float)
        self._has_noise = bool(np.any(self._noise > 0))
        self._mixture = None
        if actuator_noise is not None:
            w, m, sd = (np.asarray(v, dtype=float).reshape(-1) for v in actuator_noise)
            if not (w.shape == m.shape == sd.shape) or w.size == 0:
                raise ValueError("actuator_noise needs equal-length weights, means and stds")
            if np.any(w <= 0) or abs(w.sum() - 1.0) > 1e-9 or np.any(sd < 0):
                raise ValueError(
                    f"actuator_noise weights must be > 0 and sum to 1, stds >= 0; got {w}, {sd}"
                )
            self._mixture = (np.cumsum(w), m, sd)
        self.n_params = int(policy.n_params)
        self._policy = None
        self.set_policy(policy)
        self.rng = np.random.default_rng(0)

        self._observer = observer
        if observer is None:
            self._input = self.DeclareVectorInputPort("observation", self.observation_size)
        else:
            if observer.size != self.observation_size or state_size is None:
                raise ValueError("observer.size must equal observation_size; give state_size")
            self._input = self.DeclareVectorInputPort("state", int(state_size))
        self._param_index = self.DeclareNumericParameter(BasicVector(self._policy.params))
        self._command_state = self.DeclareDiscreteState(da)
        self.DeclareStateOutputPort("command", self._command_state)
        # An unrestricted update: at a control instant Drake applies it before the discrete
        # updates of the same instant, so a discrete plant's step from k * period already
        # uses decision k (as a continuous plant does), not decision k - 1.
        if update == "unrestricted":
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                self.control_period, 0.0, self._decide_unrestricted
            )
        else:
            self.DeclarePeriodicDiscreteUpdateEvent(self.control_period, 0.0, self._decide_discrete)
        self.clear_record()
        # The most common task takes the short path of _decide_plain_choice (unless a
        # subclass decides otherwise).
        self._plain_choice = (
            type(self)._decide is PolicySystem._decide
            and self._values is not None
            and not self._has_noise
            and self._mixture is None
            and self._observer is not None
        )

    # ------------------------------------------------------------ policy/params
    @property
    def discrete(self) -> bool:
        return self._values is not None

    @property
    def policy(self):
        """The system's own copy of the policy (its params follow the context at each step)."""
        return self._policy

    def set_policy(self, policy) -> None:
        """Swap in another policy of the same structure (same ``n_params`` and action set)."""
        if not callable(getattr(policy, "sample", None)):
            raise TypeError(f"policy must have a sample(states, rng) method, got {policy!r}")
        if int(policy.n_params) != self.n_params:
            raise ValueError(
                f"policy has {policy.n_params} parameters, this PolicySystem was built for "
                f"{self.n_params}; build a new diagram for it"
            )
        discrete = getattr(policy, "discrete", None)
        if discrete is not None and bool(discrete) != self.discrete:
            want = "discrete" if self.discrete else "continuous (box)"
            raise ValueError(f"the action space is {want}, got {type(policy).__name__}")
        if self.discrete and getattr(policy, "n_actions", len(self._values)) != len(self._values):
            raise ValueError(
                f"policy has n_actions={policy.n_actions}, the action set has "
                f"{len(self._values)} actions"
            )
        action_dim = getattr(policy, "action_dim", None)
        if not self.discrete and action_dim is not None and action_dim != self.action_dim:
            raise ValueError(
                f"policy has action_dim={action_dim}, the actuators need {self.action_dim}"
            )
        self._policy = copy.deepcopy(policy)
        self._synced = np.array(self._policy.params, dtype=float).tobytes()

    def set_params(self, context, params: np.ndarray) -> None:
        """Write a parameter vector into this system's numeric parameter in ``context``."""
        p = np.asarray(params, dtype=float).reshape(-1)
        if p.shape != (self.n_params,):
            raise ValueError(f"params has {p.size} entries, expected {self.n_params}")
        self.GetMyMutableContextFromRoot(context).get_mutable_numeric_parameter(
            self._param_index
        ).SetFromVector(p)

    def get_params(self, context) -> np.ndarray:
        """The parameter vector held in the root (diagram) ``context``."""
        return (
            self.GetMyContextFromRoot(context)
            .get_numeric_parameter(self._param_index)
            .CopyToVector()
        )

    def _sync_params(self, context) -> None:
        if self.n_params == 0:
            return
        p = context.get_numeric_parameter(self._param_index).get_value()
        key = p.tobytes()  # a byte comparison is the cheapest exact test on a small vector
        if key != self._synced:
            self._policy.params = p
            self._synced = key

    # ----------------------------------------------------------------- events
    def _decide_unrestricted(self, context, state) -> None:
        state.get_mutable_discrete_state().set_value(self._command_state, self._decide(context))

    def _decide_discrete(self, context, discrete_state) -> None:
        if self._plain_choice:
            self._decide_plain_choice(context, discrete_state)
            return
        discrete_state.set_value(self._command_state, self._decide(context))

    def _decide_plain_choice(self, context, discrete_state) -> None:
        """:meth:`_decide` for the most common task, a discrete action set without noise
        and the observation computed here: the same steps in fewer Python calls."""
        t, obs, raw = self._observe_and_sample(context)
        index, command = self._command_of_fast(raw, t)  # raises for a bad action
        self._times.append(t)
        self._obs.append(obs)
        self._raw.append(index)
        self._cmd.append(command)
        discrete_state.set_value(self._command_state, command)

    def _decide(self, context) -> np.ndarray:
        """The command of the decision at the context's time (recorded here).

        The per-decision path of every Drake rollout: few numpy calls on small arrays."""
        t, obs, raw = self._observe_and_sample(context)
        index, command = self._command_of_fast(raw, t)
        if self._has_noise:
            command = command + self._noise * self.rng.standard_normal(self.action_dim)
        self._times.append(t)
        self._obs.append(obs)
        if self._mixture is not None:
            # The plant's disturbance: the policy's (clipped) action is the recorded one.
            if self._low is not None:
                command = np.clip(command, self._low, self._high)
            self._raw.append(command.copy())
            command = command + self.draw_actuator_noise(self.rng, self.action_dim)
        else:
            self._raw.append(index if self._values is not None else command.copy())
        if self._low is not None:
            command = np.clip(command, self._low, self._high)
        self._cmd.append(command)
        return command

    def _observe_and_sample(self, context) -> tuple[float, np.ndarray, np.ndarray]:
        """The decision's time, its checked observation and the policy's raw action."""
        x = self._input.Eval(context)
        if self._observer is None:
            obs = np.array(x, copy=True)
            finite = bool(np.isfinite(obs).all())
        else:
            obs, finite = self._observer.one_checked(x)
        t = context.get_time()
        if not finite:
            raise SimulationDiverged(f"the observation is not finite at t = {t:.4g} s: {obs}")
        if self.n_params:
            self._sync_params(context)
        return t, obs, np.asarray(self._policy.sample(obs[None, :], self.rng))

    def _command_of_fast(self, raw_action: np.ndarray, time: float) -> tuple[int, np.ndarray]:
        """:meth:`command_of` without its checks for the common case, an integer index
        inside the action set (the commands are never modified, so no copy is made)."""
        if self._values is not None and raw_action.size == 1 and raw_action.dtype.kind in "iu":
            index = int(raw_action.flat[0])
            if 0 <= index < len(self._values):
                return index, self._commands[index]
        return self.command_of(raw_action, time)

    def draw_actuator_noise(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` independent draws of the actuator-noise mixture (zeros without one).

        Each draw takes one uniform for the component and one standard normal, in that order.
        """
        if self._mixture is None:
            return np.zeros(size)
        cum, mean, std = self._mixture
        k = np.minimum(np.searchsorted(cum, rng.random(size), side="right"), cum.size - 1)
        return mean[k] + std[k] * rng.standard_normal(size)

    def command_of(
        self, raw_action: np.ndarray, time: float = float("nan")
    ) -> tuple[int, np.ndarray]:
        """``(index, command)`` of one policy sample (index ``-1`` for box actions)."""
        if self.discrete:
            if raw_action.size != 1 or (
                raw_action.dtype.kind not in "iu"
                and raw_action.flat[0] != round(raw_action.flat[0])
            ):
                raise ValueError(
                    f"the policy returned {raw_action!r} at t = {time:.4g} s, expected one "
                    f"integer action index"
                )
            index = int(raw_action.flat[0])
            if not 0 <= index < len(self._values):
                raise ValueError(
                    f"action {index} at t = {time:.4g} s is outside the action set "
                    f"{{0, ..., {len(self._values) - 1}}}"
                )
            return index, self._values[index].copy()
        a = raw_action.reshape(-1).astype(float)
        if a.size != self.action_dim:
            raise ValueError(
                f"the policy returned an action of shape {raw_action.shape} at t = "
                f"{time:.4g} s, expected {self.action_dim} entries"
            )
        if not np.all(np.isfinite(a)):
            raise ValueError(f"the policy returned a non-finite action {a} at t = {time:.4g} s")
        return -1, a

    # ----------------------------------------------------------------- record
    def clear_record(self) -> None:
        self._times: list[float] = []
        self._obs: list[np.ndarray] = []
        self._raw: list = []
        self._cmd: list[np.ndarray] = []

    def decision_times(self) -> np.ndarray:
        """``(T,)`` simulated times of the decisions so far."""
        return np.array(self._times, dtype=float)

    def record(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(observations (T, ds), actions, commands (T, da))`` of the decisions so far.

        ``actions`` are indices ``(T,)`` for a discrete action set, and for a box the
        noisy commands before clipping ``(T, da)``.
        """
        obs = np.array(self._obs).reshape(-1, self.observation_size)
        cmd = np.array(self._cmd).reshape(-1, self.action_dim)
        if self.discrete:
            raw = np.array(self._raw, dtype=np.int64)
        else:
            raw = np.array(self._raw).reshape(-1, self.action_dim)
        return obs, raw, cmd

    def behaviour_log_prob(
        self, observations: np.ndarray, actions: np.ndarray
    ) -> np.ndarray | None:
        """``log pi_b(a_t | s_t)`` of recorded actions under the policy and the action noise.

        Discrete: ``log pi(index | s)`` (noise acts on the command, not on the choice). Box
        without noise: the policy's ``log_prob``. Box with Gaussian noise: exact for policies
        with a Gaussian or deterministic linear mean (``mean(s)``, optional ``sigma``), the
        convolution ``N(mean, sigma^2 + std^2)``. ``None`` where no density exists.
        """
        pol = self._policy
        if self.discrete or not self._has_noise:
            log_prob = getattr(pol, "log_prob", None)
            if log_prob is None:
                return None
            try:
                return np.asarray(log_prob(observations, actions), dtype=float)
            except NotImplementedError:
                return None
        mean_fn = getattr(pol, "mean", None)
        if mean_fn is None:
            return None
        sigma = float(getattr(pol, "sigma", 0.0)) if getattr(pol, "stochastic", True) else 0.0
        var = sigma**2 + self._noise**2
        if np.any(var <= 0):
            return None
        d = actions - mean_fn(observations)
        return -0.5 * np.sum(d * d / var + np.log(2.0 * np.pi * var), axis=1)


# ------------------------------------------------------------------ mountain car
class MountainCarSystem(LeafSystem):
    """The mountain car of §4.5.2 as a discrete-time Drake system.

    State ``(x, xdot)`` (discrete), input ``force`` [N], output ``state``. The update is
    :func:`statrl_drake.envs.classic.mountain_car_step`, once per ``period``. It fires half a
    period after each control instant (``(k + 1/2) period``): a policy acting at ``k period``
    then sees exactly the book's ``s_k``, and its force is held when ``s_{k+1}`` is computed
    (two periodic updates at the same instant would both read the old values).

    The one coordinate is named :attr:`coordinate` (``"car"``): scenario observation and
    initial-state entries refer to it like a joint.
    """

    coordinate = "car"

    def __init__(self, params: MountainCarParams, period: float) -> None:
        super().__init__()
        self.params = params
        self.period = float(period)
        self._force = self.DeclareVectorInputPort("force", 1)
        self._state = self.DeclareDiscreteState(2)
        self.DeclareStateOutputPort("state", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.5 * self.period, self._update)

    def _update(self, context, discrete_state) -> None:
        s = context.get_discrete_state(self._state).get_value()
        force = self._force.Eval(context)
        if not np.all(np.isfinite(force)):
            raise SimulationDiverged(f"mountain car force {force} at t = {context.get_time()}")
        s_next = mountain_car_step(s[None, :], force[:1], self.params)[0]
        discrete_state.get_mutable_vector(self._state).SetFromVector(s_next)

    def set_state(self, context, x: float, xdot: float) -> None:
        self.GetMyMutableContextFromRoot(context).SetDiscreteState(
            self._state, np.array([x, xdot], dtype=float)
        )


# ----------------------------------------------------------------- gym actions
class ActionToCommand(LeafSystem):
    """A Gymnasium action on input port ``action`` to the actuator ``command``.

    Discrete: the ``action`` port is abstract-valued (Gymnasium hands over a Python int),
    and the command is ``action_values[action]``; an index outside the set raises. Box: the
    port is a vector, clipped to the bounds. The output is cached on the input only, so it is
    recomputed once per Gymnasium step, not at every physics step.
    """

    def __init__(
        self,
        action_values: np.ndarray | None = None,
        box_low: np.ndarray | None = None,
        box_high: np.ndarray | None = None,
    ) -> None:
        super().__init__()
        if action_values is not None:
            self._values = np.atleast_2d(np.asarray(action_values, dtype=float))
            da = self._values.shape[1]
            self._action = self.DeclareAbstractInputPort("action", AbstractValue.Make(0))
        else:
            self._values = None
            self._low = np.asarray(box_low, dtype=float)
            self._high = np.asarray(box_high, dtype=float)
            da = self._low.shape[0]
            self._action = self.DeclareVectorInputPort("action", da)
        self.DeclareVectorOutputPort(
            "command",
            da,
            self._calc_command,
            prerequisites_of_calc={self.input_port_ticket(self._action.get_index())},
        )

    def _calc_command(self, context, output: BasicVector) -> None:
        a = self._action.Eval(context)
        if self._values is None:
            output.SetFromVector(np.clip(np.asarray(a, dtype=float), self._low, self._high))
            return
        index = int(np.asarray(a).reshape(-1)[0])
        if not 0 <= index < len(self._values) or index != np.asarray(a).reshape(-1)[0]:
            raise ValueError(
                f"action {a!r} is outside the action set {{0, ..., {len(self._values) - 1}}}"
            )
        output.SetFromVector(self._values[index])


# -------------------------------------------------------------------- actuation
def _no_index() -> np.ndarray:
    return np.zeros(0, dtype=np.int64)


def _no_value() -> np.ndarray:
    return np.zeros(0)


@dataclass(frozen=True)
class ActuationLayout:
    """Where the commands go: one row per scenario actuator, in action order.

    Attributes
    ----------
    actuation_index:
        ``(da,)`` index of each actuator in the plant's actuation vector.
    position_index, velocity_index:
        ``(da,)`` index of the actuated joint's position and velocity in the state ``[q; v]``.
    kp, kd:
        ``(da,)`` PD gains; ``nan`` for a force/torque actuator (command applied directly).
        ``kd`` is 0 where the plant's joint damping carries the ``- kd v`` term
        (``plant.pd_damping: joint``).
    n_actuation:
        Size of the plant's actuation input.
    held_actuation_index, held_position_index, held_velocity_index, held_kp, held_kd,
    held_target:
        ``(nh,)`` the same for the joints held by a PD controller at a constant
        ``held_target`` (the scenario's ``held_joints``; empty by default).
    """

    actuation_index: np.ndarray
    position_index: np.ndarray
    velocity_index: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    n_actuation: int
    held_actuation_index: np.ndarray = field(default_factory=_no_index)
    held_position_index: np.ndarray = field(default_factory=_no_index)
    held_velocity_index: np.ndarray = field(default_factory=_no_index)
    held_kp: np.ndarray = field(default_factory=_no_value)
    held_kd: np.ndarray = field(default_factory=_no_value)
    held_target: np.ndarray = field(default_factory=_no_value)

    @property
    def pd(self) -> np.ndarray:
        return ~np.isnan(self.kp)


def add_actuation(
    builder: DiagramBuilder,
    layout: ActuationLayout,
    command: OutputPort,
    plant_state: OutputPort,
    n_state: int,
) -> OutputPort:
    """The plant's actuation from the commands, with PD control where the layout asks.

    For actuator ``i`` without gains ``u[j_i] = c_i``; with gains ``u[j_i] = kp_i (c_i -
    q_i) - kd_i v_i`` (target position ``c_i``, target velocity 0). A held joint ``h`` gets
    ``u[j_h] = kp_h (target_h - q_h) - kd_h v_h`` with its constant target. All of it is
    linear, so the controller is :class:`MatrixGain` s, a :class:`ConstantVectorSource` (for
    held joints) and an :class:`Adder`: the physics loop runs no Python. Returns the output
    port to connect to the plant's actuation input.
    """
    da = layout.actuation_index.shape[0]
    gain_cmd = np.zeros((layout.n_actuation, da))
    gain_state = np.zeros((layout.n_actuation, n_state))
    for i in range(da):
        j = int(layout.actuation_index[i])
        if layout.pd[i]:
            gain_cmd[j, i] = layout.kp[i]
            gain_state[j, int(layout.position_index[i])] = -layout.kp[i]
            gain_state[j, int(layout.velocity_index[i])] = -layout.kd[i]
        else:
            gain_cmd[j, i] = 1.0
    held_offset = np.zeros(layout.n_actuation)
    for h, j in enumerate(layout.held_actuation_index):
        kp, kd = layout.held_kp[h], layout.held_kd[h]
        held_offset[int(j)] = kp * layout.held_target[h]
        gain_state[int(j), int(layout.held_position_index[h])] = -kp
        gain_state[int(j), int(layout.held_velocity_index[h])] = -kd
    from_command = builder.AddNamedSystem("command_to_actuation", MatrixGain(gain_cmd))
    builder.Connect(command, from_command.get_input_port())
    held = layout.held_actuation_index.size > 0
    if not (layout.pd.any() or held):
        return from_command.get_output_port()
    from_state = builder.AddNamedSystem("pd_state_feedback", MatrixGain(gain_state))
    builder.Connect(plant_state, from_state.get_input_port())
    adder = builder.AddNamedSystem("pd_sum", Adder(3 if held else 2, layout.n_actuation))
    builder.Connect(from_command.get_output_port(), adder.get_input_port(0))
    builder.Connect(from_state.get_output_port(), adder.get_input_port(1))
    if held:
        offset = builder.AddNamedSystem("held_targets", ConstantVectorSource(held_offset))
        builder.Connect(offset.get_output_port(), adder.get_input_port(2))
    return adder.get_output_port()
