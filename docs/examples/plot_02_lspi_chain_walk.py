"""
LSPI on the chain walk
======================

Least-squares policy iteration (book ch. 2) on the 10-state chain walk of §5.1.5: 50
episodes of a uniform random policy, Gaussian kernels over the states copied over the two
actions (eq. 3.1), and the fixed-point (LSTD-Q) estimator. The chain is a
:class:`~statrl_drake.envs.TabularMDP`, so the learned Q-function can be compared with the
exact ``Q*`` from value iteration.
"""

# %%
import matplotlib.pyplot as plt
import numpy as np

from statrl_drake.envs import chain_walk_ch5
from statrl_drake.features import ConstantFeature, FeatureConcat, GaussianKernel, StateActionCopy
from statrl_drake.policies import UniformPolicy
from statrl_drake.value import policy_iteration

mdp = chain_walk_ch5()
data = mdp.rollout(UniformPolicy(2), n_episodes=50, horizon=10, rng=np.random.default_rng(0))

# phi(s, a): five Gaussians over the states and a constant, one copy per action.
kernels = FeatureConcat([GaussianKernel([1, 3, 5, 7, 9], sigma=1.5), ConstantFeature()])
features = StateActionCopy(kernels, 2)
result = policy_iteration(features, mdp.gamma, episodes=data, estimator="fixed_point")
print(f"{result.n_iterations} iterations, converged: {result.converged}")

# %%
# The learned greedy policy against the optimal one (0 = left, 1 = right):
states = mdp.state_labels[:, None]
print("learned:", result.policy.greedy_actions(states))
print("optimal:", mdp.optimal_policy())

# %%
# Q-values, learned and exact
# ---------------------------
# LSPI estimates the Q-function of the policy it evaluated last; at convergence that policy
# is greedy in it, so it is compared with ``Q*``. Up to the approximation by six kernels,
# the two actions cross where the optimal policy changes direction.
_, q_star, _ = mdp.value_iteration()
q_hat = result.policy.q_values(states)
fig, ax = plt.subplots(figsize=(6.5, 3.4))
for a, (name, colour) in enumerate([("left", "tab:blue"), ("right", "tab:orange")]):
    ax.plot(mdp.state_labels, q_star[:, a], "o--", color=colour, label=f"Q*(s, {name})")
    ax.plot(mdp.state_labels, q_hat[:, a], "-", color=colour, label=f"LSPI Q(s, {name})")
ax.set(xlabel="state", ylabel="Q", title="chain walk: LSPI from 500 random transitions")
ax.legend(ncol=2, fontsize="small")
fig.tight_layout()
plt.show()
