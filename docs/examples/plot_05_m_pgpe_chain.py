"""
M-PGPE on the continuous chain walk
===================================

Model-based policy search (book §10.2-10.3): collect a fixed budget of real transitions
once, fit a transition model ``p-hat(s' | s, a)`` to them, and run PGPE on trajectories
drawn from the model, which cost no further real samples. The task is the continuous chain
walk of §10.3.1 (:class:`~statrl_drake.envs.continuous_chain.ContinuousChainWalk`): a
position in ``[0, 10]``, reward 1 inside ``(4, 6)``, here with the bimodal noise that sends
the walker the wrong way half of the time.

This is a reduced version of one run of Figure 10.5: 20 updates instead of the book's 100,
300 artificial episodes per batch instead of 1000, so it builds in seconds and the gain is
modest; ``statrl run fig10_5`` runs the book's protocol (100 runs, with the GP model and
IW-PGPE beside LSCDE).
"""

# %%
import matplotlib.pyplot as plt
import numpy as np

from statrl_drake.density import LSCDE
from statrl_drake.envs.continuous_chain import ContinuousChainWalk, six_gaussian_policy
from statrl_drake.model_based import m_pgpe
from statrl_drake.policies import GaussianPrior

task = ContinuousChainWalk("bimodal")
policy = six_gaussian_policy()  # a = sum_i theta_i exp(-(s - c_i)^2 / 2), six centres
prior = GaussianPrior(np.zeros(6), 1.0)  # PGPE's prior over theta: mean eta, std tau

# %%
# 20 random episodes of 10 steps are the whole real budget: 200 transitions. LSCDE is
# fitted to them; then each of 20 updates rolls 300 artificial episodes for the gradient
# and 300 for the baseline. After every update the current prior is tested on the real
# task (test episodes are never learned from).
result = m_pgpe(
    task,
    LSCDE(n_centers=100, random_state=0),
    policy,
    prior,
    budget_episodes=20,
    n_iterations=20,
    n_artificial=300,
    n_baseline=300,
    horizon=task.horizon,
    gamma=task.gamma,
    learning_rate=0.3,
    rng=np.random.default_rng(0),
    test_episodes=100,
)
print("real transitions used:", result.real_episodes.n_episodes * result.real_episodes.horizon)
print(f"real return: {result.test_returns[0]:.2f} before, {result.test_returns[-1]:.2f} after")

# %%
# The real return of the current prior's policies after every update, and beside it the
# model's own estimate (the mean artificial return of each update's batch): where the two
# part, the policy is exploiting the model's errors.
fig, ax = plt.subplots(figsize=(6.5, 3.4))
ax.plot(result.test_iterations, result.test_returns, "o-", label="real task (100 episodes)")
ax.plot(
    np.arange(1, len(result.search.returns) + 1),
    result.search.returns,
    "--",
    label="model's estimate",
)
ax.set(
    xlabel="M-PGPE update",
    ylabel="discounted return",
    title="M-PGPE with LSCDE, bimodal chain walk",
)
ax.legend()
fig.tight_layout()
plt.show()

# %%
# The learned mean policy: where it pushes from each position (the box is ``[-5, 5]``).
s = np.linspace(0, 10, 101)[:, None]
policy.params = result.final_prior.eta
fig, ax = plt.subplots(figsize=(6.5, 2.8))
ax.plot(s[:, 0], np.clip(policy.mean(s)[:, 0], -5, 5))
ax.axvspan(4, 6, color="tab:green", alpha=0.15, label="reward region")
ax.set(xlabel="position s", ylabel="action a", title="the final prior's mean policy")
ax.legend()
fig.tight_layout()
plt.show()
