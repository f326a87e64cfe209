"""The brush on a canvas as a discrete-time Drake LeafSystem (book §7.4.2).

:class:`BrushSystem` holds the footprint pose ``(x, y, r, heading)`` plus the last move's
``(reward, blocked, finished)`` as discrete state, and the canvas (the brush's full
:class:`~statrl_drake.sumie.brush.BrushState` and the list of footprints painted so far) as
abstract state. Ports:

- input ``action``: the turning angle (Action 1);
- output ``state``: the six features ``(omega, phi, d, kappa1, kappa2, l)``, computed from
  the abstract state only (no direct feedthrough from ``action``);
- output ``reward``: the last move's reward.

Event order. The brush moves on a periodic unrestricted update every ``period`` seconds at
offset ``period / 2``; a :class:`~statrl_drake.drake.systems.PolicySystem` with the same
period decides at offsets 0. So decision ``k`` (at ``k * period``, from the features of
footprint ``k``) drives move ``k`` (at ``(k + 1/2) * period``), and ``T`` moves take
``T * period`` seconds. Once the stroke is finished the brush stops moving.

:func:`draw_in_diagram` builds policy + brush into a diagram and draws one stroke; with the
same seed it gives the same footprints as :func:`statrl_drake.sumie.env.draw` with
``greedy=False`` (both draw one standard normal per decision from the same Generator).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from statrl_drake.drake.systems import PolicySystem
from statrl_drake.sumie import brush as _b
from statrl_drake.sumie.env import Stroke

__all__ = ["BrushSystem", "build_brush_diagram", "draw_in_diagram"]


class BrushSystem(LeafSystem):
    """The brush agent on one shape (module docstring).

    Parameters
    ----------
    shape : StrokeShape
        The shape to paint.
    style : {"upright", "oblique"}
    period : float
        Seconds between moves.
    capacity : int
        Earlier circles remembered for the coverage label.
    reward : {"graded", "capped"}
        The reading of the reward (:mod:`statrl_drake.sumie.brush`).
    """

    def __init__(
        self,
        shape,
        style: str = "upright",
        period: float = 1.0,
        capacity: int = 512,
        reward: str = _b.DEFAULT_REWARD,
    ):
        super().__init__()
        _b.check_style(style)
        _b.check_reward(reward)
        self.reward = reward
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"period must be positive, got {period}")
        self.bank = _b.ShapeBank.of([shape])
        self.style = style
        self.period = float(period)
        self.capacity = int(capacity)
        start = _b.start_state(self.bank, [0], style, self.capacity)
        self._action = self.DeclareVectorInputPort("action", 1)
        self._pose = self.DeclareDiscreteState(BasicVector(self._pose_of(start, 0.0, 0.0, 0.0)))
        self._canvas = self.DeclareAbstractState(
            AbstractValue.Make({"brush": start, "footprints": [self._footprint(start)]})
        )
        self.DeclareVectorOutputPort(
            "state",
            _b.STATE_DIM,
            self._calc_state,
            prerequisites_of_calc={self.abstract_state_ticket(self._canvas)},
        )
        self.DeclareVectorOutputPort(
            "reward", 1, self._calc_reward, prerequisites_of_calc={self.xd_ticket()}
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.period, 0.5 * self.period, self._move)

    @staticmethod
    def _pose_of(st, reward, blocked, finished):
        return np.array(
            [
                st.centre[0, 0],
                st.centre[0, 1],
                st.radius[0],
                st.heading[0],
                reward,
                blocked,
                finished,
            ]
        )

    @staticmethod
    def _footprint(st):
        return (st.centre[0].copy(), float(st.radius[0]), st.tip[0].copy(), float(st.heading[0]))

    def _calc_state(self, context, output):
        canvas = context.get_abstract_state(self._canvas).get_value()
        output.SetFromVector(_b.features(self.bank, canvas["brush"])[0])

    def _calc_reward(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._pose).get_value()[4:5])

    def _move(self, context, state):
        pose = context.get_discrete_state(self._pose).get_value()
        if pose[6] > 0:  # finished: the brush is lifted
            return
        canvas = context.get_abstract_state(self._canvas).get_value()
        a = self._action.Eval(context)
        new, _, reward, blocked, finished = _b.step(
            self.bank, canvas["brush"], a, self.style, self.reward
        )
        footprints = [*canvas["footprints"], self._footprint(new)]
        state.get_mutable_abstract_state(self._canvas).set_value(
            {"brush": new, "footprints": footprints}
        )
        state.get_mutable_discrete_state(self._pose).SetFromVector(
            self._pose_of(new, reward[0], float(blocked[0]), float(finished[0]))
        )

    def footprints(self, context):
        """The footprints painted so far: a list of ``(centre, radius, tip, heading)``."""
        sub = self.GetMyContextFromRoot(context)
        return list(sub.get_abstract_state(self._canvas).get_value()["footprints"])


def build_brush_diagram(
    shape, policy, style: str = "upright", period: float = 1.0, reward: str = _b.DEFAULT_REWARD
):
    """``(diagram, brush, policy_system)``: a PolicySystem acting on a BrushSystem."""
    builder = DiagramBuilder()
    brush = builder.AddSystem(BrushSystem(shape, style, period, reward=reward))
    pol = builder.AddSystem(
        PolicySystem(policy, observation_size=_b.STATE_DIM, control_period=period, action_dim=1)
    )
    builder.Connect(brush.GetOutputPort("state"), pol.get_input_port(0))
    builder.Connect(pol.GetOutputPort("command"), brush.get_input_port(0))
    return builder.Build(), brush, pol


def draw_in_diagram(
    shape,
    policy,
    style: str,
    rng: np.random.Generator,
    n_moves: int,
    reward: str = _b.DEFAULT_REWARD,
) -> Stroke:
    """Simulate ``n_moves`` moves of the policy on ``shape`` in a Drake diagram."""
    period = 1.0
    diagram, brush, pol = build_brush_diagram(shape, policy, style, period, reward)
    pol.rng = rng
    sim = Simulator(diagram)
    rewards, blocked = [], []

    sim.Initialize()
    context = sim.get_mutable_context()
    for k in range(int(n_moves)):
        # Past move k's instant ((k + 1/2) period), before decision k + 1.
        sim.AdvanceTo((k + 0.75) * period)
        pose = brush.GetMyContextFromRoot(context).get_discrete_state(0).get_value()
        rewards.append(pose[4])
        blocked.append(bool(pose[5]))
        if pose[6] > 0:
            break
    prints = brush.footprints(context)
    return Stroke(
        centres=np.array([p[0] for p in prints]),
        radii=np.array([p[1] for p in prints]),
        tips=np.array([p[2] for p in prints]),
        headings=np.array([p[3] for p in prints]),
        rewards=np.array(rewards),
        blocked=np.array(blocked, dtype=bool),
        finished=bool(brush.GetMyContextFromRoot(context).get_discrete_state(0).get_value()[6]),
    )
