"""Planning on transition models: receding-horizon control with CEM and MPPI.

A fitted transition model (:mod:`statrl_drake.density`, as a
:class:`~statrl_drake.model_based.ModelEnv` or as the stochastic Drake plant) or a task's
exact dynamics is planned through by sampling action sequences of horizon ``H`` and
scoring each by its mean return over ``K`` sampled model trajectories; the receding-horizon
controller applies the first action and replans at the next decision. This is the
practitioner's alternative to learning a policy on the model (M-PGPE, ch. 10).

- :class:`CEMPlanner`, :class:`MPPIPlanner`: the planners (batched over start states).
- :class:`RecedingHorizonPolicy`: a planner as a policy; :class:`PlannerSystem`: as a Drake
  LeafSystem with the ports of :class:`~statrl_drake.drake.systems.PolicySystem`.
- :class:`ModelEnvReturns`, :class:`DrakePlantReturns`, :class:`DrakeStepModel`: what is
  planned on (numpy, the learned Drake plant, a task's own Drake plant).

>>> import numpy as np
>>> from statrl_drake.envs.continuous_chain import ContinuousChainWalk
>>> from statrl_drake.model_based import ModelEnv
>>> from statrl_drake.planning import CEMPlanner, RecedingHorizonPolicy
>>> task = ContinuousChainWalk("bimodal")
>>> model = ModelEnv.like(task, task.true_model())  # or a fitted LSCDE
>>> planner = CEMPlanner(task.action_low, task.action_high, horizon=3, population=50,
...                      elites=5, n_samples=4, gamma=task.gamma)
>>> mpc = RecedingHorizonPolicy(planner, model)
>>> episodes = task.rollout(mpc, 20, 10, np.random.default_rng(0))
>>> bool(episodes.returns(task.gamma).mean() > 5.0)
True
"""

from statrl_drake.planning.base import Plan, SequencePlanner
from statrl_drake.planning.cem import CEMPlanner
from statrl_drake.planning.models import (
    DrakePlantReturns,
    DrakeStepModel,
    ModelEnvReturns,
    OpenLoopModel,
    as_open_loop,
)
from statrl_drake.planning.mppi import MPPIPlanner

__all__ = [
    "CEMPlanner",
    "DrakePlantReturns",
    "DrakeStepModel",
    "MPPIPlanner",
    "ModelEnvReturns",
    "OpenLoopModel",
    "Plan",
    "PlannerStats",
    "PlannerSystem",
    "RecedingHorizonPolicy",
    "SequencePlanner",
    "as_open_loop",
]


def __getattr__(name: str):
    # The receding-horizon pieces import Drake; load them on first use only.
    if name in ("PlannerStats", "PlannerSystem", "RecedingHorizonPolicy"):
        from statrl_drake.planning import mpc

        return getattr(mpc, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
