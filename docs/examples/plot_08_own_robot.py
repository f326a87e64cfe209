"""
A robot of your own, from a scenario file
=========================================

Any Drake model becomes a task for every learner and planner through one YAML file and no
Python. Here the file is ``examples/scenarios/pydrake_pendulum.yaml``: the simple pendulum
that ships with pydrake (``package://drake/examples/pendulum/Pendulum.urdf``), swung up
with a torque of at most 2.5 N m, half of what holding it level needs, so it has to pump
energy. The scenario's schema is that of every robot of the package
(:mod:`statrl_drake.drake.scenario`); :doc:`/guide/own_robot` goes through it field by
field.

We load it with :meth:`DrakeEnv.from_yaml <statrl_drake.drake.DrakeEnv.from_yaml>`, look
at its boxes and its reward, fit LSCDE (§10.1) to ten random episodes and run twenty
M-PGPE updates (§10.2) on the learned model: the recipe that
``statrl run own_robot --set scenario=PATH`` runs, with CEM-MPC, MPPI-MPC and model-free
PGPE beside it.
"""

# %%
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from statrl_drake.density import LSCDE
from statrl_drake.drake import DrakeEnv
from statrl_drake.features import ConstantFeature, FeatureConcat, LinearStateFeatures
from statrl_drake.model_based import UniformBoxPolicy, m_pgpe
from statrl_drake.policies import DeterministicLinearPolicy, GaussianPrior

# The repository's examples/scenarios/ folder (this script lives in docs/examples/).
scenario_file = Path("../../examples/scenarios/pydrake_pendulum.yaml")
env = DrakeEnv.from_yaml(scenario_file)
print(env)
print("observation:", env.observed_names())
print("  box:", env.state_low, "to", env.state_high)
print("action box:", env.action_low, "to", env.action_high, "(N m on joint 'theta')")
print("reward:", env.scenario.reward.name, env.scenario.reward.params)
print(f"control period {env.control_period} s, horizon {env.horizon} steps")

# %%
# The reward on observations
# --------------------------
# A learned model predicts observations, so learning on it needs the reward ``r(s, a, s')``
# from observations alone. :meth:`~statrl_drake.drake.DrakeEnv.reward` computes it, and on
# logged episodes it equals the reward the rollout engine computed from the plant's state.
# Here ``cos(theta - pi)``: +1 upright, -1 hanging down.
random_policy = UniformBoxPolicy(env.action_low, env.action_high)
budget = env.rollout(random_policy, 10, env.horizon, np.random.default_rng(0))  # 1,000 steps
s, a, s_next = budget.states[:, :-1], budget.actions, budget.states[:, 1:]
gap = np.abs(env.reward(s, a, s_next) - budget.rewards).max()
print(f"{budget.n_episodes} random episodes; reward from observations vs engine: {gap:.1e}")

# %%
# M-PGPE on an LSCDE model of the random budget
# ----------------------------------------------
# :func:`~statrl_drake.model_based.m_pgpe` fits LSCDE (300 centres, widths and ridge by
# cross-validation) to the budget's 1,000 transitions ``(theta, thetadot, torque) ->
# (theta', thetadot')`` and makes it an environment with
# :meth:`~statrl_drake.drake.DrakeEnv.model_env`: the scenario's reward, its start states
# (:meth:`~statrl_drake.drake.DrakeEnv.sample_initial_states`) and boxes, a drawn angle
# wrapped back into ``[-pi, pi)``. Each update draws 100 policy parameter vectors from the
# Gaussian prior, rolls each through the model for the gradient and 100 more for the
# optimal baseline, then steps the prior. The policy is
# ``a = 2.5 * theta^T [standardised (theta, thetadot); 1]``, clipped into the action box.
# Every 4 updates the prior's draws are tested on 10 episodes of the real pendulum.
states = budget.states.reshape(-1, env.state_dim)
features = FeatureConcat(
    [LinearStateFeatures(env.state_dim, states.mean(axis=0), states.std(axis=0)), ConstantFeature()]
)
policy = DeterministicLinearPolicy(features, env.action_dim, action_scale=env.action_high)
prior = GaussianPrior(np.zeros(policy.n_params), np.ones(policy.n_params))
gamma = 0.95
result = m_pgpe(
    env,
    LSCDE(n_centers=300, random_state=0),
    policy,
    prior,
    budget_episodes=budget.n_episodes,
    real_episodes=budget,
    n_iterations=20,
    n_artificial=100,
    n_baseline=100,
    horizon=env.horizon,
    gamma=gamma,
    learning_rate=0.2,
    rng=np.random.default_rng(1),
    test_episodes=10,
    test_every=4,
)
print("after updates:", result.test_iterations)
print("real return:  ", np.round(result.test_returns, 2))

# %%
# The prior's policies are very varied (``tau`` starts at 1), so the real return of its
# draws is noisy. The policy of the final prior's mean, ``eta``, on 20 real episodes, with
# random torques from the same start states:
policy.params = result.final_prior.eta
test = {
    "random torques": env.rollout(random_policy, 20, env.horizon, np.random.default_rng(2)),
    "M-PGPE, the prior's mean": env.rollout(policy, 20, env.horizon, np.random.default_rng(2)),
}
for name, episodes in test.items():
    returns = episodes.returns(gamma)
    se = returns.std(ddof=1) / np.sqrt(returns.size)
    print(f"{name:25s} discounted return {returns.mean():6.2f} ± {se:.2f} (s.e.)")

# %%
# Left: the discounted return (``gamma`` 0.95) of the prior's draws on the model (each
# update's 100 artificial episodes) and on the real pendulum; the gap between the two is
# what the model gets wrong. Right: the bob's height above the pin, ``-0.5 cos(theta)`` m,
# in the first three of those test episodes (the reward is this height over 0.5 m). A policy
# linear in ``(theta, thetadot)`` cannot balance the bob upright; the one M-PGPE finds
# pushes with the swing, and from some start states keeps the pendulum turning over the
# top, which is worth more than hanging.
t = np.arange(env.horizon + 1) * env.control_period
fig, (left, right) = plt.subplots(1, 2, figsize=(9.5, 3.9))
left.plot(np.arange(result.search.returns.size), result.search.returns, ":", label="on the model")
left.plot(result.test_iterations, result.test_returns, "o-", label="on the real pendulum")
left.axhline(
    test["random torques"].returns(gamma).mean(), color="0.5", ls="--", lw=1, label="random torques"
)
left.set(xlabel="M-PGPE update", ylabel="discounted return", title="M-PGPE on LSCDE")
left.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncols=3)
for (name, episodes), color in zip(test.items(), ("0.6", "C0"), strict=True):
    for k in range(3):
        height = -0.5 * np.cos(episodes.states[k, :, 0])
        right.plot(t, height, color=color, label=name if k == 0 else None)
right.set(xlabel="time (s)", ylabel="bob height (m)", title="three test episodes")
right.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncols=2)
fig.tight_layout()
plt.show()

# %%
# The same from the command line, over several runs, with CEM-MPC, MPPI-MPC and model-free
# PGPE beside M-PGPE, paired t-tests against random torques and a Meshcat recording of
# each learned behaviour (:doc:`/guide/own_robot`):
#
# .. code-block:: bash
#
#    statrl run own_robot --set scenario=examples/scenarios/pydrake_pendulum.yaml
