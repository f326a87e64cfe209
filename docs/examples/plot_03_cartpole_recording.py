"""
The Drake cart-pole: LSPI and a Meshcat recording
=================================================

The swing-up inverted pendulum of §4.5.1 as a Drake diagram: a pole on a cart, three
forces, the book's reward ``cos(phi)``. :func:`~statrl_drake.drake.make_env` builds the
diagram once from its scenario file (``systems/cartpole.yaml``); every episode resets its
context. The env has the same ``rollout`` as the numpy tasks, so the learners do not know
Drake is there.

We run a few rounds of on-policy LSPI with Gibbs improvement and the book's kernels, then
record one episode of the learned policy with Drake's Meshcat as a self-contained HTML
page, shown at the bottom.
"""

# %%
import warnings

import matplotlib.pyplot as plt
import numpy as np

from statrl_drake.drake import make_env, record
from statrl_drake.envs.classic import BookPendulum
from statrl_drake.value import IllConditionedWarning, policy_iteration

# sphinx_gallery_start_ignore
__import__("logging").getLogger("drake").setLevel("WARNING")  # no "Meshcat listening" line
# sphinx_gallery_end_ignore
env = make_env("cartpole")
print(env)
features = BookPendulum().book_features()  # 4 x 4 Gaussians over (angle, speed), x 3 forces
rng = np.random.default_rng(0)

# %%
# On-policy LSPI
# --------------
# Each round collects 10 episodes of 100 control steps (0.1 s each) with the current
# policy and evaluates it on those alone; 5 fresh test episodes measure each policy. The
# Gibbs temperature falls as ``1 / round`` (the book's ``tau = round`` raises it; see
# ``experiments/classic_lspi.py``, which runs this over 10 trials and all three tasks).
test_returns = []


def collect(policy, iteration):
    test = env.rollout(policy, 5, 100, rng)  # test episodes, never learned from
    test_returns.append(test.rewards.sum(axis=1).mean())
    return env.rollout(policy, 10, 100, rng)


with warnings.catch_warnings():
    warnings.simplefilter("ignore", IllConditionedWarning)  # the first round's data is thin
    result = policy_iteration(
        features,
        0.95,
        collect=collect,
        rule="gibbs",
        tau=lambda it: 1.0 / it,
        max_iterations=3,
        tol=0.0,
    )
final = env.rollout(result.policy, 5, 100, rng)
test_returns.append(final.rewards.sum(axis=1).mean())
print("mean test sum of rewards per round:", np.round(test_returns, 1))

# %%
# With 10 training and 5 test episodes per round the curve is noisy from one seed to the
# next; the point here is the machinery. Below: the test returns, and one episode of the
# final policy (the one recorded next): the pole's angle, 0 upright.
episode = env.rollout(result.policy, 1, 100, np.random.default_rng(1))
t = np.arange(episode.horizon + 1) * env.control_period
fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.2))
left.plot(np.arange(len(test_returns)), test_returns, "o-")
left.set(xlabel="policy-iteration round", ylabel="sum of rewards", title="test returns")
right.plot(t, np.angle(np.exp(1j * episode.states[0, :, 0])))  # wrapped to (-pi, pi]
right.set(xlabel="time (s)", ylabel="pole angle (rad)", title="the final policy, one episode")
fig.tight_layout()
plt.show()

# %%
# The Meshcat recording
# ---------------------
# :func:`~statrl_drake.drake.record` simulates one episode (``seed`` as in ``rollout``) and
# saves ``Meshcat.StaticHtml()``: a file that plays offline in any browser.
path = record(env, result.policy, "cartpole_swingup.html", seed=1)
print("wrote", path.name)
