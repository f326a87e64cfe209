"""Receding-horizon control: plan on a model, apply the first action, replan.

:class:`RecedingHorizonPolicy` is a planner and its model behind the policy interface
(``sample(states, rng)``, no parameters), so it acts wherever a policy acts: the batched
numpy envs and :class:`~statrl_drake.model_based.ModelEnv` (one plan per episode of the
batch, all solved at once), and inside a Drake task's diagram through its
:class:`~statrl_drake.drake.systems.PolicySystem` (``DrakeEnv.rollout`` or
``statrl_drake.drake.record``). :class:`PlannerSystem` is that PolicySystem built around a
planner: the same ports (input ``observation``, or ``state`` with an observer; output
``command``), the same event (a periodic unrestricted update at the control period) and
the same action box and actuator noise.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from statrl_drake.drake.systems import PolicySystem
from statrl_drake.planning.models import as_open_loop
from statrl_drake.policies import ParameterFree

__all__ = ["PlannerStats", "PlannerSystem", "RecedingHorizonPolicy"]


@dataclass
class PlannerStats:
    """Counters shared by a policy and its copies (a PolicySystem plans with a copy)."""

    decisions: int = 0
    """Calls to ``sample`` (each plans for every row of its batch)."""
    plans: int = 0
    """Start states planned for."""
    seconds: float = 0.0
    """Wall time spent planning."""
    cpu_seconds: float = 0.0
    """CPU time of this process spent planning (``time.process_time``)."""
    expected_returns: list = field(default_factory=list)
    """The planner's model estimate of each plan's return, in order."""

    @property
    def seconds_per_decision(self) -> float:
        return self.seconds / self.decisions if self.decisions else float("nan")

    @property
    def cpu_seconds_per_decision(self) -> float:
        return self.cpu_seconds / self.decisions if self.decisions else float("nan")


class RecedingHorizonPolicy(ParameterFree):
    """Model-predictive control as a policy: ``a_t`` = first action of the plan from ``s_t``.

    At each call ``sample(states (N, ds), rng)`` the planner plans for every row from the
    warm start (the previous plan shifted by one step, the box centre at the first
    decision) and returns the first actions ``(N, da)``. The warm start is dropped by
    :meth:`reset`, when the batch size changes, and when ``rng`` is another Generator than
    at the last call: the Drake engine gives every episode its own Generator, so a new
    episode starts from the box centre. Deterministic given ``rng`` (the planner draws
    everything from it).

    Copies (``copy.deepcopy``, as a PolicySystem makes) share the planner, the model and
    :attr:`stats`, and start without a warm start: the model is only read.

    Parameters
    ----------
    planner : CEMPlanner or MPPIPlanner
    model
        A :class:`~statrl_drake.model_based.ModelEnv` or an
        :class:`~statrl_drake.planning.models.OpenLoopModel`.
    """

    stochastic = False
    discrete = False

    def __init__(self, planner, model, stats: PlannerStats | None = None) -> None:
        if not callable(getattr(planner, "plan", None)):
            raise TypeError(f"planner must have plan(model, states, rng), got {planner!r}")
        self.planner = planner
        self.model = as_open_loop(model)
        self.action_dim = planner.action_dim
        self.stats = PlannerStats() if stats is None else stats
        self.reset()

    def reset(self) -> None:
        """Forget the warm start: the next decision plans from the box centre."""
        self._warm: np.ndarray | None = None
        self._rng = None

    def __deepcopy__(self, memo) -> RecedingHorizonPolicy:
        return RecedingHorizonPolicy(self.planner, self.model, self.stats)

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        s = np.asarray(states, dtype=float)
        if s.ndim == 1:
            s = s[None, :]
        if rng is not self._rng or self._warm is None or self._warm.shape[0] != s.shape[0]:
            self._warm = None
        self._rng = rng
        start, cpu = time.perf_counter(), time.process_time()
        plan = self.planner.plan(self.model, s, rng, init=self._warm)
        self.stats.seconds += time.perf_counter() - start
        self.stats.cpu_seconds += time.process_time() - cpu
        self.stats.decisions += 1
        self.stats.plans += s.shape[0]
        self.stats.expected_returns.extend(plan.expected_return.tolist())
        self._warm = self.planner.shift(plan.actions)
        return plan.actions[:, 0].copy()


class PlannerSystem(PolicySystem):
    """A receding-horizon planner as a Drake LeafSystem, in place of a PolicySystem.

    Every ``control_period`` it reads its input (``observation``, or the plant ``state``
    mapped by ``observer``), plans on its model with the system's Generator :attr:`rng`
    and holds the first action as its ``command`` output (box-clipped, actuator noise as
    configured): a :class:`~statrl_drake.drake.systems.PolicySystem` whose policy is a
    :class:`RecedingHorizonPolicy`, so ports, events, parameters and the decision record
    are those documented there. The warm start is dropped at ``t = 0`` (a rewound
    simulator starts a new episode) as well as whenever :attr:`rng` is replaced.

    Parameters
    ----------
    planner, model
        As for :class:`RecedingHorizonPolicy`.
    observation_size, control_period, **kwargs
        As for :class:`~statrl_drake.drake.systems.PolicySystem`; the action box defaults
        to the planner's.
    """

    def __init__(self, planner, model, observation_size: int, control_period: float, **kwargs):
        kwargs.setdefault("box_low", planner.action_low)
        kwargs.setdefault("box_high", planner.action_high)
        kwargs.setdefault("action_dim", planner.action_dim)
        super().__init__(
            RecedingHorizonPolicy(planner, model), observation_size, control_period, **kwargs
        )

    @property
    def stats(self) -> PlannerStats:
        return self.policy.stats

    def _decide(self, context) -> np.ndarray:
        if context.get_time() == 0.0:
            self.policy.reset()
        return super()._decide(context)
