"""Ball balancing on a tray held by a 7-DOF arm, the robot task of Sugiyama (2015) §8.3.

The diagram is the book's Fig. 8.3, two feedback loops:

    plant --state--> BallOnTrayObserver --(x, xdot) per tray axis--> PolicySystem
    PolicySystem --target angles a_t (every 0.2 s)--> TargetInterpolator
    TargetInterpolator --(a_t + u adot_t, adot_t)--> PD (MatrixGain, Adder) --> plant (2 ms)

- the plant (``systems/ball_balancing.yaml``): ``models/urdf/wam_tray.urdf``, a WAM-sized arm
  hanging from the ceiling with five joints welded, the wrist roll and the elbow pitch
  driven, a circular tray of radius 0.24 m at the end effector, and
  ``models/urdf/tray_ball.urdf``, a free ball rolling on it with Drake's contact model
  (discrete plant at 2 ms; it can roll off and fall);
- :class:`BallOnTrayObserver`: the ball's position and velocity in the tray's frame, per
  axis: ``(x_roll, xdot_roll, x_pitch, xdot_pitch)``, ``x_roll`` along the tray's y axis
  (the wrist roll tilts the tray about its x axis) and ``x_pitch`` along its x axis;
- :class:`~statrl_drake.drake.systems.PolicySystem`: the learned policy, an
  :class:`~statrl_drake.policies.IndependentPolicies` of one Gaussian policy per axis,
  each on its own ``(x, xdot)``, as the book's two subsystems (:func:`book_policy`);
- :class:`TargetInterpolator`: the book's ``a_{t,u} = a_t + u adot_t`` with ``adot_t =
  (a_t - a_{t-1}) / 0.2`` and ``a_0`` the initial joint angle;
- the PD law ``tau = mu_p * (a_{t,u} - alpha) + mu_d * (adot_t - alphadot)`` built from
  Drake's MatrixGain and Adder (C++), plus a constant gravity compensation (below). Not
  Drake's PidController: its integral state, unused here, would make the diagram
  continuous and hand the discrete plant to an error-controlled integrator.

Choices the book leaves open (documented in the YAML and the URDFs): the arm's dimensions and
masses, the ball (radius 0.02 m, 0.03 kg, friction 0.6), the PD gains, and a constant
feed-forward torque that cancels gravity at the nominal pose, the ball's weight at the
tray's centre included (``gravity_compensation``), so that the action ``a = 0`` holds the
tray level; without it the elbow would sag by ``tau_g / kp`` ~ 8 mrad and the ball would
start rolling at once. A ball off the centre still tilts the tray by its moment over the
PD stiffness (~1e-4 rad at 0.05 m), as on a real arm. Actions are joint angles
relative to that nominal pose (the tray level), which is what the book's ``a^2`` cost
suggests. The book's initial mean is not level, though: its -0.5 on the kernel at (-0.2, 0)
commands -0.068 rad with the ball at rest at the centre and -0.16 rad at x = -0.05 m, enough
to roll the ball off within about a second (see :mod:`statrl_drake.experiments.fig8_5`).
"""

import copy
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder, ConstantVectorSource, MatrixGain, VectorLogSink

from statrl_drake.data import Episodes
from statrl_drake.drake.diagram import COMMAND_INPUT, add_task
from statrl_drake.drake.errors import InvalidSampleError
from statrl_drake.drake.registry import Replay, RobotTask, register_task
from statrl_drake.drake.scenario import INTERPOLATIONS, Scenario, ScenarioError, load_scenario
from statrl_drake.drake.systems import PolicySystem
from statrl_drake.features import GaussianKernel
from statrl_drake.policies import GaussianLinearPolicy, IndependentPolicies
from statrl_drake.rollout import FunctionSampler, draw_one

__all__ = [
    "BOOK_CENTERS",
    "BOOK_MU",
    "BallBalancing",
    "BallOnTrayObserver",
    "CENTER_SETS",
    "GRID_CENTERS",
    "REWARD_PARAMS",
    "TargetInterpolator",
    "ball_reward",
    "book_policy",
    "with_options",
]

BOOK_CENTERS = np.array(
    [[-0.2, -0.4], [-0.2, 0.0], [-0.1, 0.4], [0.0, -0.4], [0.0, 0.0], [0.0, 0.4],
     [0.1, -0.4], [0.2, 0.0], [0.2, 0.4]]
)  # fmt: skip
"""The 9 kernel centres ``(x, xdot)`` of §8.3 as printed (both subsystems)."""

GRID_CENTERS = np.array(
    [[-0.2, -0.4], [-0.2, 0.0], [-0.2, 0.4], [0.0, -0.4], [0.0, 0.0], [0.0, 0.4],
     [0.2, -0.4], [0.2, 0.0], [0.2, 0.4]]
)  # fmt: skip
"""The 3 x 3 grid ``{-0.2, 0, 0.2} x {-0.4, 0, 0.4}`` in the printed order. The printed list
is this grid except for its 3rd and 7th centres, ``(-0.1, 0.4)`` and ``(0.1, -0.4)``, which
break both the grid and its symmetry; both carry ``mu_1 = 0``, so the initial policy is the
same under either reading, the coverage of the state space is not."""

CENTER_SETS = {"printed": BOOK_CENTERS, "grid": GRID_CENTERS}

BOOK_MU = np.array([-0.5, -0.5, 0.0, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
"""The book's initial mean parameters ``mu_1`` (§8.3); ``sigma_1 = 0.1``."""

OBSERVATION_NAMES = ("x_roll", "xdot_roll", "x_pitch", "xdot_pitch")

REWARD_NAME = "ball_on_tray"
"""The reward this task computes (``reward.name`` of its scenario)."""
REWARD_PARAMS = ("position_weight", "velocity_weight", "action_weight", "width")
"""``reward.params`` of ``ball_on_tray``: ``r = exp(-(wp x'^2 + wv xdot'^2 + wa a^2) /
(2 width^2))`` per axis (§8.3; ``width`` is the book's ``0.24 / 2``)."""


def _scenario_of(scenario) -> Scenario:
    """The task's scenario (a :class:`Scenario`, a name in ``systems/`` or a path), with the
    ``ball_on_tray`` and ``target_interpolator`` sections and this task's reward."""
    s = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if isinstance(scenario, Scenario):
        s.validate(s.origin)
    if s.ball_on_tray is None:
        raise ScenarioError(f"{s.origin}: ball_on_tray: the ball-balancing task needs one")
    if s.reward.name != REWARD_NAME or set(s.reward.params) != set(REWARD_PARAMS):
        raise ScenarioError(
            f"{s.origin}: reward: this task computes {REWARD_NAME!r} with params "
            f"{', '.join(REWARD_PARAMS)}; got {s.reward.name!r} with {sorted(s.reward.params)}"
        )
    if not s.reward.params["width"] > 0:
        raise ScenarioError(f"{s.origin}: reward.params.width: must be positive")
    return s


def with_options(
    scenario: Scenario, interpolation: str | None = None, pitch_axis_sign: float | None = None
) -> Scenario:
    """A copy of ``scenario`` with another target interpolation or ``x_pitch`` orientation."""
    out = copy.deepcopy(scenario)
    if interpolation is not None:
        out.target_interpolator.interpolation = interpolation
    if pitch_axis_sign is not None:
        out.ball_on_tray.pitch_axis_sign = float(pitch_axis_sign)
    out.loaded_from(scenario.origin)
    return out.validate(scenario.origin)


def ball_reward(
    next_obs: np.ndarray, actions: np.ndarray, params: Mapping[str, float]
) -> np.ndarray:
    """Per-axis rewards ``(..., 2)`` of the next observations ``(..., 4)`` and actions
    ``(..., 2)``: ``exp(-(5 x'^2 + xdot'^2 + a^2) / (2 * 0.12^2))`` (§8.3) with the
    scenario's ``reward.params`` (:data:`REWARD_PARAMS`)."""
    o = np.asarray(next_obs, dtype=float)
    a = np.asarray(actions, dtype=float)
    x, v = o[..., 0::2], o[..., 1::2]
    q = (
        params["position_weight"] * x**2
        + params["velocity_weight"] * v**2
        + params["action_weight"] * a**2
    )
    return np.exp(-q / (2.0 * params["width"] ** 2))


def book_policy(
    sigma: float = 0.1, mu: np.ndarray | None = None, centers: str = "printed"
) -> IndependentPolicies:
    """The book's two subsystem policies: 9 Gaussian kernels of width 0.1 on ``(x, xdot)``,
    ``mu_1`` of §8.3 and ``sigma_1 = 0.1``; roll (state 0-1, action 0), pitch (2-3, 1).
    ``centers``: ``"printed"`` (:data:`BOOK_CENTERS`) or ``"grid"`` (:data:`GRID_CENTERS`)."""
    if centers not in CENTER_SETS:
        raise ValueError(f"centers must be one of {tuple(CENTER_SETS)}, got {centers!r}")
    features = GaussianKernel(CENTER_SETS[centers], sigma=0.1)
    mu = BOOK_MU if mu is None else np.asarray(mu, dtype=float)
    parts = [GaussianLinearPolicy(features, mu=mu[:, None], sigma=sigma) for _ in range(2)]
    return IndependentPolicies(parts, [[0, 1], [2, 3]])


# ------------------------------------------------------------------ systems
class BallOnTrayObserver(LeafSystem):
    """The ball's state on the tray: ``(x_roll, xdot_roll, x_pitch, xdot_pitch)``.

    Input ``plant_state`` (the plant's ``[q; v]``); output ``observation``: the ball centre's
    position in the tray frame (origin at the centre of the top surface) along the tray's
    y axis (roll) and x axis (pitch), and its velocity relative to the tray, expressed in
    the tray frame; the pitch components are multiplied by ``pitch_sign``
    (``ball_on_tray.pitch_axis_sign`` of the scenario). Evaluated only at decisions, in Python,
    on a private plant context.
    """

    def __init__(self, plant, tray_frame, ball_frame, pitch_sign: float = 1.0) -> None:
        super().__init__()
        if pitch_sign not in (1.0, -1.0):
            raise ValueError(f"pitch_sign must be 1 or -1, got {pitch_sign}")
        self.pitch_sign = float(pitch_sign)
        self._plant = plant
        self._tray = tray_frame
        self._ball = ball_frame
        self._context = plant.CreateDefaultContext()
        n = plant.num_positions() + plant.num_velocities()
        self._input = self.DeclareVectorInputPort("plant_state", n)
        self.DeclareVectorOutputPort("observation", 4, self._calc)

    def ball_in_tray(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p_TB, v_TB)``, each ``(3,)``, of a plant state ``x``."""
        self._plant.SetPositionsAndVelocities(self._context, x)
        p = self._plant.CalcRelativeTransform(self._context, self._tray, self._ball)
        v = self._ball.CalcSpatialVelocity(self._context, self._tray, self._tray)
        return p.translation(), v.translational()

    def observe(self, x: np.ndarray) -> np.ndarray:
        p, v = self.ball_in_tray(x)
        return np.array([p[1], v[1], self.pitch_sign * p[0], self.pitch_sign * v[0]])

    def _calc(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.observe(self._input.Eval(context)))


class TargetInterpolator(LeafSystem):
    """The book's desired joint trajectory between decisions (§8.3).

    ``a_{t,u} = a_t + u adot_t``, ``adot_t = (a_t - a_{t-1}) / period``, ``u`` the time since
    decision ``t``; ``a_0`` is the initial joint angle (set per episode with
    :meth:`reset`). Input ``target`` (the policy's command ``a_t``); output
    ``desired_state`` ``(a_{t,u}, adot_t)``, a function of the state ``(a_{t-1}, a_t, t)``
    and the time only (no feedthrough). The state is latched by a periodic discrete update
    at each decision instant, after the policy's (unrestricted) update of that instant. The
    plant's 2 ms step from the decision instant runs in the same discrete phase and so reads
    the previous segment at ``u = period``: the PD law is applied at ``u = 0.002, 0.004,
    ..., 0.2`` of each cycle, the book's own list. ``mode="continuous"`` starts the segment
    at ``a_{t-1}`` instead (``target_interpolator.interpolation`` of the scenario).
    """

    def __init__(self, size: int, period: float, mode: str = "book") -> None:
        super().__init__()
        if mode not in INTERPOLATIONS:
            raise ValueError(f"mode must be one of {INTERPOLATIONS}, got {mode!r}")
        self.size = int(size)
        self.period = float(period)
        self.mode = mode
        self._input = self.DeclareVectorInputPort("target", self.size)
        self._state = self.DeclareDiscreteState(2 * self.size + 1)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._latch)
        self.DeclareVectorOutputPort(
            "desired_state",
            2 * self.size,
            self._calc,
            {self.time_ticket(), self.discrete_state_ticket(self._state)},
        )

    def reset(self, context, initial_angles: np.ndarray) -> None:
        """Start an episode at ``a_0 = initial_angles`` (until the first decision the
        desired state is ``(a_0, 0)``)."""
        a0 = np.asarray(initial_angles, dtype=float).reshape(self.size)
        x = np.concatenate([a0, a0, [-self.period]])
        self.GetMyMutableContextFromRoot(context).SetDiscreteState(self._state, x)

    def _latch(self, context, discrete_state) -> None:
        x = context.get_discrete_state(self._state).get_value()
        a = self._input.Eval(context)
        out = np.concatenate([x[self.size : 2 * self.size], a, [context.get_time()]])
        discrete_state.get_mutable_vector(self._state).SetFromVector(out)

    def desired(self, t: float, x: np.ndarray) -> np.ndarray:
        """``(a_{t,u}, adot_t)`` at time ``t`` of the state ``x = (a_{t-1}, a_t, t_k)``."""
        n = self.size
        prev, target = x[:n], x[n : 2 * n]
        u = min(t - x[2 * n], self.period)
        rate = (target - prev) / self.period
        start = target if self.mode == "book" else prev
        return np.concatenate([start + u * rate, rate])

    def _calc(self, context, output: BasicVector) -> None:
        x = context.get_discrete_state(self._state).get_value()
        output.SetFromVector(self.desired(context.get_time(), x))


# ------------------------------------------------------------------ the env
@dataclass
class BallRollout:
    """What one episode did besides its :class:`~statrl_drake.data.Episodes` row.

    ``fell_at`` is the first step ``t`` whose next state has the ball off the tray (its
    centre farther than the tray radius from the tray's centre), ``-1`` if it stayed on;
    the rewards from that step on are 0. ``times``, ``joints`` ``(M, 4)`` (wrist, elbow
    angle, wrist, elbow rate), ``desired`` ``(M, 4)`` (desired angles and rates) and
    ``ball`` ``(M, 3)`` (position in the tray frame) are sampled every ``trace_period``;
    ``plant_states`` ``(M, nx)`` for replay.
    """

    fell_at: int
    times: np.ndarray
    joints: np.ndarray
    desired: np.ndarray
    ball: np.ndarray
    plant_states: np.ndarray


@register_task("ball_balancing")
class BallBalancing(RobotTask):
    """Ball balancing with a 7-DOF arm, a Drake diagram (book §8.3, Fig. 8.3).

    **Observation.** ``(x_roll, xdot_roll, x_pitch, xdot_pitch)`` [m, m/s]: the ball in the
    tray frame along its y (roll) and x (pitch) axes, and its velocity relative to the tray.

    **Action.** Target angles ``(a_roll, a_pitch)`` [rad] of the wrist roll and the elbow
    pitch, relative to the nominal pose (tray level), every 0.2 s, passed as they are (the
    URDF's joint limits of +-1.5 rad stop the arm); the scenario's ``actions`` box
    (``clip: false``) spans the joint limits for random actions and Gymnasium.

    **Dynamics.** The module docstring's diagram: interpolated targets tracked by PD control
    at 2 ms with gravity compensation at the nominal pose; the ball rolls on the tray under
    Drake's point contact (friction 0.6).

    **Reward.** The sum over the two axes of ``exp(-(5 x'^2 + xdot'^2 + a^2) / (2 *
    0.12^2))`` (:func:`ball_reward`); :meth:`subsystem_rewards` gives each axis' own, which
    each subsystem learns from. Zero from the step the ball leaves the tray.

    **Start state.** Arm at the nominal pose at rest; the ball at rest on the tray at
    ``x_roll, x_pitch ~ U[-0.05, 0.05]``.

    **Episode end.** After ``T = 20`` steps (4 s). A ball that rolls off the tray falls past
    the arm (only tray and ball collide); the episode still runs to ``T`` so every episode has
    the same length, with rewards 0 from the fall on and ``BallRollout.fell_at`` recording
    the step. A ball off the tray has its spin stopped at every decision (see
    :meth:`_settle_fallen_ball`; its flight clear of the rim is unchanged).

    **Source.** Sugiyama (2015), *Statistical Reinforcement Learning*, §8.3.

    Parameters
    ----------
    scenario:
        A :class:`~statrl_drake.drake.scenario.Scenario` with the ``ball_on_tray`` and
        ``target_interpolator`` sections, or the path of its YAML (default: the book's,
        ``systems/ball_balancing.yaml``).
    trace_period:
        Sampling period [s] of the fine trajectory log (:class:`BallRollout`).
    """

    scenario_name = "ball_balancing"
    discrete = False
    n_actions = None
    initial_states_unavailable_reason = (
        "an observation, the ball's position and velocity on the tray, does not determine "
        "the plant's state (the arm's joint angles, the ball's height and spin); episodes "
        "start from sample_initial_state"
    )
    reward_unavailable_reason = (
        "its reward is 0 from the first step the ball is off the tray on, whichever state "
        "the ball is in later: a function of the episode so far, not of (s, a, s')"
    )

    def __init__(
        self, scenario: Scenario | str | os.PathLike | None = None, trace_period: float = 0.01
    ) -> None:
        self.scenario = _scenario_of(self.scenario_name if scenario is None else scenario)
        self.tray = self.scenario.ball_on_tray
        self.trace_period = float(trace_period)
        self._diagrams: dict[int, dict] = {}
        self._built = self._built_for(book_policy())

    def _built_for(self, policy) -> dict:
        """The diagram for policies of ``policy.n_params`` parameters (built once each; the
        PolicySystem's parameter has a fixed size)."""
        n = int(policy.n_params)
        if n not in self._diagrams:
            self._diagrams[n] = self._build(policy)
        self._built = self._diagrams[n]
        return self._built

    # ----------------------------------------------------------- properties
    @property
    def control_period(self) -> float:
        return self.scenario.control_period

    @property
    def horizon(self) -> int:
        return self.scenario.horizon

    observation_dim = 4
    state_dim = 4
    action_dim = 2
    observed_names = OBSERVATION_NAMES

    @property
    def action_low(self) -> np.ndarray:
        """``(2,)`` lower corner of the target angles (``actions.low``)."""
        return np.asarray(self.scenario.actions.low, dtype=float)

    @property
    def action_high(self) -> np.ndarray:
        """``(2,)`` upper corner of the target angles (``actions.high``)."""
        return np.asarray(self.scenario.actions.high, dtype=float)

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, 4)`` observations of start states (the ball at rest on the tray)."""
        observe = self._built["observer"].observe
        return np.array([observe(self.sample_initial_state(rng)) for _ in range(int(n))])

    # ----------------------------------------------------------- diagram
    def add_observer(self, builder, handle):
        """:func:`~statrl_drake.drake.diagram.add_task`'s hook: the ball-on-tray observer on
        the plant state; its output is what the policy acts on."""
        s, plant = self.scenario, handle.plant
        try:
            tray = plant.GetFrameByName(self.tray.tray_frame)
            ball_body = plant.GetBodyByName(self.tray.ball_body)
        except RuntimeError as err:
            raise ScenarioError(f"{s.origin}: ball_on_tray: {err}") from err
        if not ball_body.is_floating_base_body():
            raise ScenarioError(f"{s.origin}: ball_on_tray.ball_body: {self.tray.ball_body!r} "
                                "is not a free body")  # fmt: skip
        observer = builder.AddNamedSystem(
            "ball_observer",
            BallOnTrayObserver(plant, tray, ball_body.body_frame(), self.tray.pitch_axis_sign),
        )
        builder.Connect(plant.get_state_output_port(), observer.get_input_port())
        return observer.get_output_port()

    def policy_system(self, policy) -> PolicySystem:
        """:func:`~statrl_drake.drake.diagram.add_task`'s hook: the policy acts on the 4
        observations every control period and commands the 2 target angles."""
        return PolicySystem(policy, 4, self.scenario.control_period, action_dim=2)

    def add_command_path(self, builder, handle, command) -> dict:
        """:func:`~statrl_drake.drake.diagram.add_task`'s hook: the commanded target angles
        go through the target interpolator to a PD law on the two driven joints, with the
        gravity compensation of :meth:`_gravity_torque`, into the plant's actuation."""
        s, plant = self.scenario, handle.plant
        interp = builder.AddNamedSystem(
            "interpolator",
            TargetInterpolator(2, s.control_period, s.target_interpolator.interpolation),
        )
        builder.Connect(command, interp.get_input_port())
        layout = handle.layout
        nx = handle.n_state
        kp, kd = layout.kp, np.array([a.pd.kd for a in s.actuators])
        gain_desired = np.zeros((layout.n_actuation, 4))
        gain_state = np.zeros((layout.n_actuation, nx))
        for i in range(2):
            j = int(layout.actuation_index[i])
            gain_desired[j, i], gain_desired[j, 2 + i] = kp[i], kd[i]
            gain_state[j, int(layout.position_index[i])] = -kp[i]
            gain_state[j, int(layout.velocity_index[i])] = -kd[i]
        from_desired = builder.AddNamedSystem("pd_desired", MatrixGain(gain_desired))
        from_state = builder.AddNamedSystem("pd_state", MatrixGain(gain_state))
        feedforward = builder.AddNamedSystem(
            "gravity_compensation", ConstantVectorSource(self._gravity_torque(plant, handle))
        )
        total = builder.AddNamedSystem("pd_sum", Adder(3, layout.n_actuation))
        builder.Connect(interp.get_output_port(), from_desired.get_input_port())
        builder.Connect(plant.get_state_output_port(), from_state.get_input_port())
        builder.Connect(from_desired.get_output_port(), total.get_input_port(0))
        builder.Connect(from_state.get_output_port(), total.get_input_port(1))
        builder.Connect(feedforward.get_output_port(), total.get_input_port(2))
        builder.Connect(total.get_output_port(), plant.get_actuation_input_port())
        return {"interpolator": interp}

    def _build(self, policy) -> dict:
        """The diagram (:func:`~statrl_drake.drake.diagram.add_task` with this task's hooks,
        then the loggers); ``policy=None`` exports the command input (the target angles) as
        the diagram input ``action`` and the observer's output as ``observation``
        (Gymnasium)."""
        builder = DiagramBuilder()
        parts = add_task(builder, self, COMMAND_INPUT if policy is None else policy)
        handle, plant = parts.handle, parts.handle.plant
        observer, interp = parts.extra["observer"], parts.extra["interpolator"]
        policy_system = None
        if policy is None:
            builder.ExportInput(parts.driver.get_input_port(), "action")
            builder.ExportOutput(parts.observation, "observation")
        else:
            policy_system = parts.driver
        tray = plant.GetFrameByName(self.tray.tray_frame)
        ball_body = plant.GetBodyByName(self.tray.ball_body)
        layout, nx = handle.layout, handle.n_state
        state_log = builder.AddNamedSystem("state_log", VectorLogSink(nx, self.trace_period))
        builder.Connect(plant.get_state_output_port(), state_log.get_input_port())
        desired_log = builder.AddNamedSystem("desired_log", VectorLogSink(4, self.trace_period))
        builder.Connect(interp.get_output_port(), desired_log.get_input_port())
        diagram = builder.Build()
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        joint_index = np.concatenate([layout.position_index, layout.velocity_index])
        return {
            "diagram": diagram, "simulator": simulator, "context": context, "plant": plant,
            "handle": handle, "observer": observer, "policy": policy_system, "interp": interp,
            "state_log": state_log, "desired_log": desired_log, "ball": ball_body,
            "tray": tray, "joint_index": joint_index,
        }  # fmt: skip

    def _gravity_torque(self, plant, handle) -> np.ndarray:
        """Actuation that cancels gravity on the driven joints at the nominal pose, the
        ball's weight at the tray's centre included (the nominal load)."""
        u = np.zeros(handle.layout.n_actuation)
        if not self.tray.gravity_compensation:
            return u
        context = plant.CreateDefaultContext()
        tau_g = np.array(plant.CalcGravityGeneralizedForces(context))  # on v; ball's own too
        ball = plant.GetBodyByName(self.tray.ball_body)
        weight = ball.default_mass() * np.asarray(plant.gravity_field().gravity_vector())
        # The weight acts on the tray at the contact point, the centre of its surface.
        jac = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, plant.GetFrameByName(self.tray.tray_frame),
            np.zeros(3),
            plant.world_frame(), plant.world_frame(),
        )  # fmt: skip
        tau_g = tau_g + jac.T @ weight
        nq = plant.num_positions()
        for i in range(2):
            v = int(handle.layout.velocity_index[i]) - nq
            u[int(handle.layout.actuation_index[i])] = -tau_g[v]
        return u

    # ----------------------------------------------------------- episodes
    def sample_initial_state(self, rng: np.random.Generator) -> np.ndarray:
        """The plant state ``[q; v]`` of a start: nominal arm, the ball at rest on the tray."""
        b = self._built
        plant = b["plant"]
        context = plant.CreateDefaultContext()
        lo, hi = self.tray.ball_start
        x_roll, x_pitch = rng.uniform(lo, hi), rng.uniform(lo, hi)
        X_WT = b["tray"].CalcPoseInWorld(context)
        x_tray = self.tray.pitch_axis_sign * x_pitch
        plant.SetFreeBodyPose(
            context, b["ball"], X_WT @ RigidTransform([x_tray, x_roll, self.tray.ball_radius])
        )
        plant.SetFreeBodySpatialVelocity(context, b["ball"], SpatialVelocity(np.zeros(6)))
        return np.array(plant.GetPositionsAndVelocities(context))

    def _run(self, policy, rng: np.random.Generator, horizon: int, x0=None):
        b = self._built
        context, sim = b["context"], b["simulator"]
        b["diagram"].SetDefaultContext(context)
        context.SetTime(0.0)
        x0 = self.sample_initial_state(rng) if x0 is None else np.asarray(x0, dtype=float)
        plant_context = b["plant"].GetMyMutableContextFromRoot(context)
        b["plant"].SetPositionsAndVelocities(plant_context, x0)
        ps = b["policy"]
        ps.set_params(context, policy.params)
        ps.rng = rng
        ps.clear_record()
        b["interp"].reset(context, x0[b["joint_index"][:2]])
        for log in (b["state_log"], b["desired_log"]):
            log.FindMutableLog(context).Clear()
        sim.Initialize()
        for k in range(1, horizon + 1):
            sim.AdvanceTo(k * self.control_period)
            self._settle_fallen_ball(plant_context)
        obs, actions, _ = ps.record()
        obs, actions = obs[:horizon], actions[:horizon]
        if obs.shape[0] != horizon:
            raise RuntimeError(f"the policy decided {obs.shape[0]} times, expected {horizon}")
        x_end = b["plant"].GetPositionsAndVelocities(plant_context)
        states = np.vstack([obs, b["observer"].observe(np.array(x_end))])
        return states, actions, x_end

    def _settle_fallen_ball(self, plant_context) -> bool:
        """Stop the spin of a ball that has left the tray; True if it has.

        Off the tray the ball flies free (only the tray collides with it) and, once clear of
        the rim, its spin no longer affects anything observed: its centre's path, the
        observation, does not depend on it (the rewards are 0 from the fall on anyway). A
        hard hit from the tray can spin it at several hundred rad/s, and the discrete
        plant's quaternion update then grows the quaternion's norm by a factor of
        ``sqrt(1 + (|w| h / 2)^2)`` per 2 ms step, to overflow and NaN within the 4 s
        episode. So at every decision with the ball off the tray (the criterion of
        ``BallRollout.fell_at``) its angular velocity is set to 0 and its quaternion
        renormalised; its position and translational velocity are kept.
        """
        b = self._built
        plant, ball = b["plant"], b["ball"]
        x = np.asarray(plant.GetPositionsAndVelocities(plant_context))
        p, _ = b["observer"].ball_in_tray(x)
        if np.hypot(p[0], p[1]) <= self.tray.tray_radius:
            return False
        q0, v0 = ball.floating_positions_start(), ball.floating_velocities_start_in_v()
        quat = x[q0 : q0 + 4]
        norm = float(np.linalg.norm(quat))
        if np.isfinite(norm) and norm > 0:
            x[q0 : q0 + 4] = quat / norm
        else:
            x[q0 : q0 + 4] = [1.0, 0.0, 0.0, 0.0]
        nq = plant.num_positions()
        x[nq + v0 : nq + v0 + 3] = 0.0  # angular velocity first, then translational
        plant.SetPositionsAndVelocities(plant_context, x)
        return True

    def run_episodes(
        self, policy, n_episodes, horizon, rng, *, initial_states, param_sampler
    ) -> Episodes:
        """``n_episodes`` episodes of ``policy`` (e.g. :func:`book_policy`) -> Episodes.

        ``initial_states`` is refused (see :attr:`initial_states_unavailable_reason`);
        ``param_sampler`` as in :meth:`rollout_with_info`.
        """
        self.check_initial_states(initial_states)
        return self.rollout_with_info(
            policy, n_episodes, horizon, rng, param_sampler=param_sampler
        )[0]

    def rollout_with_info(
        self,
        policy,
        n_episodes: int,
        horizon: int | None,
        rng,
        *,
        param_sampler=None,
        trace: bool = False,
    ) -> tuple[Episodes, list[BallRollout]]:
        """Episodes and a :class:`BallRollout` each.

        Episode ``k`` draws from its own child generator (``rng.spawn``): the start state,
        then the optional ``param_sampler``'s parameter vector of ``policy`` for this
        episode (``param_sampler.sample(1, rng)[0]``, the
        :class:`~statrl_drake.rollout.Sampler` protocol of every env), then the policy's
        actions.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy Generator, got {type(rng).__name__}")
        horizon = self.horizon if horizon is None else int(horizon)
        if n_episodes < 1 or horizon < 1:
            raise ValueError(f"need n_episodes >= 1 and horizon >= 1, got {n_episodes}, {horizon}")
        ps = self._built_for(policy)["policy"]
        ps.set_policy(policy)
        policy = copy.deepcopy(policy)
        states, actions, infos, logp = [], [], [], []
        for k, child in enumerate(rng.spawn(int(n_episodes))):
            try:  # a failed draw keeps the episodes finished before it
                x0 = self.sample_initial_state(child)
                if param_sampler is not None:
                    policy.params = draw_one(param_sampler, child)
            except Exception as err:
                finished = self._episodes(states, actions, infos, logp) if states else None
                raise InvalidSampleError.of(self.name, k, err, finished) from err
            s, a, _ = self._run(policy, child, horizon, x0)
            states.append(s)
            actions.append(a)
            infos.append(self._info(s, trace))
            log_prob = getattr(policy, "log_prob", None)
            if log_prob is not None and getattr(policy, "stochastic", True):
                logp.append(log_prob(s[:-1], a))
        return self._episodes(states, actions, infos, logp), infos

    def _episodes(self, states, actions, infos, logp) -> Episodes:
        """The episodes of the lists a rollout collects (rewards 0 from a fall on)."""
        states, actions = np.array(states), np.array(actions)
        rewards = self._masked_rewards(states, actions, infos).sum(axis=0)
        return Episodes(states, actions, rewards, logp_behavior=np.array(logp) if logp else None)

    def _info(self, states: np.ndarray, trace: bool) -> BallRollout:
        b = self._built
        off = np.hypot(states[1:, 0], states[1:, 2]) > self.tray.tray_radius
        fell_at = int(np.argmax(off)) if off.any() else -1
        if not trace:
            empty = np.zeros((0, 4))
            return BallRollout(fell_at, np.zeros(0), empty, empty, np.zeros((0, 3)), empty)
        log = b["state_log"].FindLog(b["context"])
        x, times = log.data().T.copy(), log.sample_times().copy()
        desired = b["desired_log"].FindLog(b["context"]).data().T.copy()
        ball = np.array([b["observer"].ball_in_tray(row)[0] for row in x])
        return BallRollout(fell_at, times, x[:, b["joint_index"]], desired, ball, x)

    def _masked_rewards(self, states, actions, infos) -> np.ndarray:
        r = np.moveaxis(ball_reward(states[:, 1:], actions, self.scenario.reward.params), -1, 0)
        for n, info in enumerate(infos):
            if info.fell_at >= 0:
                r[:, n, info.fell_at :] = 0.0
        return r

    def subsystem_rewards(self, episodes: Episodes) -> np.ndarray:
        """``(2, N, T)``: each axis' own reward (roll, pitch), 0 from a fall on."""
        s, a = episodes.states, np.asarray(episodes.actions)
        off = np.hypot(s[:, 1:, 0], s[:, 1:, 2]) > self.tray.tray_radius
        r = np.moveaxis(ball_reward(s[:, 1:], a, self.scenario.reward.params), -1, 0)
        fallen = np.cumsum(off, axis=1) > 0
        return np.where(fallen[None], 0.0, r)

    def simulate_targets(self, targets: np.ndarray, x0=None, rng=None):
        """Run the diagram with given target angles ``(T, 2)`` instead of a policy."""
        targets = np.atleast_2d(np.asarray(targets, dtype=float))
        if targets.shape[1] != 2:
            raise ValueError(f"targets has shape {targets.shape}, expected (T, 2)")
        policy = _ScriptedTargets(targets, book_policy().n_params)
        self._built_for(policy)
        rng = np.random.default_rng(0) if rng is None else rng
        self._built["policy"].set_policy(policy)
        states, actions, _ = self._run(policy, rng, targets.shape[0], x0)
        return states, actions, self._info(states, trace=True)

    # ----------------------------------------------------------- Gymnasium
    def gym_env(self, gym):
        """The task as a ``gymnasium.Env`` through ``pydrake.gym.DrakeGymEnv`` (``gym``: the
        gymnasium module; :func:`statrl_drake.drake.gym.make_gym_env` adds the time limit).

        Action: the target angles ``(a_roll, a_pitch)`` of one decision (the scenario's
        ``actions`` box); observation: ``(x_roll, xdot_roll, x_pitch, xdot_pitch)``;
        reward: the sum of the two axes' rewards of :func:`ball_reward`; ``terminated``
        when the ball leaves the tray. Decision ``k`` ends at ``k * 0.2`` s (see
        :mod:`statrl_drake.drake.gym` on ``DrakeGymEnv``'s own step).
        """
        from pydrake.gym import DrakeGymEnv

        task = self
        b = task._build(None)
        period, radius = task.control_period, task.tray.tray_radius
        diagram, simulator = b["diagram"], b["simulator"]
        stream = {"rng": np.random.default_rng()}
        last = {}

        def reward(system, context) -> float:
            obs = np.asarray(b["observer"].get_output_port().Eval(
                b["observer"].GetMyContextFromRoot(context)), dtype=float)  # fmt: skip
            if np.hypot(obs[0], obs[2]) > radius:
                return 0.0
            return float(ball_reward(obs, last["action"], task.scenario.reward.params).sum())

        def reset_handler(sim, context, seed) -> None:
            if seed is not None:
                stream["rng"] = np.random.default_rng(seed)
            x0 = task.sample_initial_state(stream["rng"])
            context.SetTime(0.0)
            b["plant"].SetPositionsAndVelocities(
                b["plant"].GetMyMutableContextFromRoot(context), x0
            )
            b["interp"].reset(context, x0[b["joint_index"][:2]])
            sim.Initialize()

        class BallGymEnv(DrakeGymEnv):
            """``DrakeGymEnv`` whose decision ``k`` ends at ``k * period``; ends on a fall."""

            def step(self, action):
                a = np.asarray(action, dtype=float).reshape(-1)
                if a.shape != (2,) or not np.all(np.isfinite(a)):
                    raise ValueError(f"action must be 2 finite target angles, got {action!r}")
                context = self.simulator.get_mutable_context()
                k = round(context.get_time() / period) + 1
                self.action_port.FixValue(context, a)
                last["action"] = a
                self.simulator.AdvanceTo(k * period)
                obs = self.observation_port.Eval(context)
                fell = bool(np.hypot(obs[0], obs[2]) > radius)
                return obs, self.reward(diagram, context), fell, False, {}

        inf = np.full(4, np.inf)
        return BallGymEnv(
            simulator=simulator,
            time_step=period,
            action_space=gym.spaces.Box(task.action_low, task.action_high, dtype=np.float64),
            observation_space=gym.spaces.Box(-inf, inf, dtype=np.float64),
            reward=reward,
            action_port_id="action",
            observation_port_id="observation",
            reset_handler=reset_handler,
        )

    def replay(self, policy, seed: int = 0, horizon=None, params=None, frame_period=None):
        """One episode of ``policy`` (``params``: a fixed parameter vector) as a
        :class:`~statrl_drake.drake.registry.Replay` of its plant states at ``trace_period``
        (``frame_period`` is the trace's; the episode is ``rollout``'s episode 0 of
        ``np.random.default_rng(seed)``)."""
        sampler = None if params is None else FunctionSampler(lambda rng: np.asarray(params))
        rng = np.random.default_rng(seed)
        _, infos = self.rollout_with_info(
            policy, 1, horizon, rng, param_sampler=sampler, trace=True
        )
        info = infos[0]
        return Replay(info.times, info.plant_states, self.scenario, self.trace_period)

    def record(self, policy, path, seed: int = 0, params=None) -> Path:
        """Meshcat HTML of one episode of ``policy`` (as
        :func:`~statrl_drake.drake.meshcat.record` records it)."""
        from statrl_drake.drake.meshcat import save_replay

        return save_replay(self.replay(policy, seed, None, params), path)

    def __repr__(self) -> str:
        return f"BallBalancing(T={self.horizon}, period={self.control_period})"


class _ScriptedTargets:
    """A policy that replays given actions in order (for :meth:`BallBalancing.simulate_targets`)."""

    stochastic = False
    discrete = False

    def __init__(self, targets: np.ndarray, n_params: int) -> None:
        self.targets = targets
        self.action_dim = targets.shape[1]
        self.n_params = int(n_params)  # the size of the diagram's policy parameter (unused)
        self.params = np.zeros(self.n_params)
        self._k = 0

    def sample(self, states, rng=None) -> np.ndarray:
        k = min(self._k, self.targets.shape[0] - 1)
        self._k += 1
        return self.targets[k][None, :]
