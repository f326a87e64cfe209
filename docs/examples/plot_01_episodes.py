"""
Episodes: the one sample container
==================================

Every learner in the package reads :class:`~statrl_drake.data.Episodes`: ``N`` episodes of
horizon ``T`` as numpy arrays. Here a uniform random policy walks the 10-state chain of
§5.1.5 (:func:`~statrl_drake.envs.chain_walk_ch5`), and we look at what comes back.
"""

# %%
# Collect a batch
# ---------------
# Every environment has ``rollout(policy, n_episodes, horizon, rng)``. Randomness comes only
# from the ``numpy.random.Generator`` passed in, so the same seed gives the same batch.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from statrl_drake import Episodes
from statrl_drake.envs import chain_walk_ch5
from statrl_drake.policies import UniformPolicy

mdp = chain_walk_ch5()
data = mdp.rollout(UniformPolicy(2), n_episodes=50, horizon=20, rng=np.random.default_rng(0))
print(data)
print("states", data.states.shape, "actions", data.actions.shape, "rewards", data.rewards.shape)

# %%
# The arrays are read-only and validated on construction: a learner never checks shapes.
# ``logp_behavior`` holds the log-probability of each action under the policy that took it,
# which importance weighting needs (ch. 4, 9).
print("log pi_b(a|s) of the first steps:", data.logp_behavior[0, :4])
try:
    data.rewards[0, 0] = 1.0
except ValueError as err:
    print("read-only:", err)

# %%
# Returns, transitions, slices
# ----------------------------
# ``returns(gamma)`` discounts each episode's rewards; ``transitions()`` flattens the batch
# into ``(s, a, r, s')`` rows, time-major, with each row's episode and step.
returns = data.returns(mdp.gamma)
flat = data.transitions()
print(f"{len(flat)} transitions; mean return {returns.mean():.3f}")
print("first rows: episode", flat.episode[:3], "step", flat.step[:3])
both = Episodes.concatenate([data[:10], data[10:]])
assert np.array_equal(both.states, data.states)

# %%
# Save and load
# -------------
# One ``.npz`` of plain arrays (never pickle); loading checks every shape again.
with tempfile.TemporaryDirectory() as tmp:
    path = Path(tmp) / "chain.npz"
    data.save(path)
    same = Episodes.load(path)
print("loaded back equal:", np.array_equal(same.rewards, data.rewards))

# %%
# Where the walk went
# -------------------
fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.2))
for n in range(5):
    left.plot(np.arange(data.horizon + 1), data.states[n, :, 0], marker=".", lw=1)
left.set(xlabel="step t", ylabel="state", title="five episodes of the uniform policy")
right.hist(returns, bins=15, color="tab:gray")
right.set(xlabel="discounted return", ylabel="episodes", title=f"{data.n_episodes} returns")
fig.tight_layout()
plt.show()
