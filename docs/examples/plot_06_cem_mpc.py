"""
CEM-MPC on a learned model
==========================

Instead of learning a policy on the model (M-PGPE), plan through it at every decision:
receding-horizon control with the cross-entropy method. At each step
:class:`~statrl_drake.planning.CEMPlanner` samples action sequences of horizon ``H``,
scores each by its mean return over a few sampled model trajectories, refits a Gaussian to
the best, and :class:`~statrl_drake.planning.RecedingHorizonPolicy` applies the first
action of the plan, then replans from the next state.

The model is LSCDE fitted to 200 random transitions of the bimodal continuous chain walk,
the same budget as the M-PGPE example; the planner never sees the real dynamics.
"""

# %%
import matplotlib.pyplot as plt
import numpy as np

from statrl_drake.density import LSCDE
from statrl_drake.envs.continuous_chain import ContinuousChainWalk
from statrl_drake.model_based import ModelEnv, UniformBoxPolicy, collect_transitions
from statrl_drake.planning import CEMPlanner, RecedingHorizonPolicy

task = ContinuousChainWalk("bimodal")
rng = np.random.default_rng(0)
random_policy = UniformBoxPolicy(task.action_low, task.action_high)
budget = task.rollout(random_policy, 20, task.horizon, rng)  # the whole real budget
model = LSCDE(n_centers=100, random_state=0).fit(*collect_transitions(budget))
learned = ModelEnv.like(task, model)  # the task's reward, start states and boxes

# %%
# Plan on the learned model, act on the real task
# -----------------------------------------------
# 3-step plans, 50 candidates, 5 elites, 4 model trajectories per candidate. The same
# planner on the task's true dynamics (:meth:`~ContinuousChainWalk.true_model`) shows what
# the model's errors cost.
planner = CEMPlanner(
    task.action_low,
    task.action_high,
    horizon=3,
    population=50,
    elites=5,
    n_samples=4,
    gamma=task.gamma,
)
runs = {
    "random actions": random_policy,
    "CEM-MPC on LSCDE": RecedingHorizonPolicy(planner, learned),
    "CEM-MPC on the true model": RecedingHorizonPolicy(
        planner, ModelEnv.like(task, task.true_model())
    ),
}
returns = {}
for name, policy in runs.items():
    episodes = task.rollout(policy, 30, task.horizon, np.random.default_rng(1))
    returns[name] = episodes.returns(task.gamma)
    print(f"{name:28s} mean discounted return {returns[name].mean():.2f}")

# %%
# The real returns of 30 test episodes each (the maximum is about 9.9).
fig, ax = plt.subplots(figsize=(6.5, 3))
ax.boxplot(list(returns.values()), orientation="horizontal")
ax.set_yticks(range(1, len(returns) + 1), list(returns))
ax.set(xlabel="discounted return on the real task", title="receding-horizon CEM")
fig.tight_layout()
plt.show()
