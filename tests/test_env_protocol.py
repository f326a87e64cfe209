"""One Env protocol: every environment's rollout has the same signature (policy, n_episodes,
horizon, rng, keyword-only initial_states and param_sampler) and every one draws start states
with sample_initial_states(n, rng)."""

import inspect

import numpy as np
import pytest

from statrl_drake.drake import DrakeEnv, ModelDiagram, RolloutPool
from statrl_drake.drake.arm import TwoJointArm
from statrl_drake.drake.ball_balancing import BallBalancing
from statrl_drake.drake.khepera import KheperaNavigation
from statrl_drake.envs import chain_walk_ch5
from statrl_drake.envs.classic import BookMountainCar, BookPendulum
from statrl_drake.envs.continuous_chain import ContinuousChainWalk
from statrl_drake.envs.lq import LinearQuadraticTask
from statrl_drake.envs.model import ModelEnv
from statrl_drake.envs.tabular import TabularMDP
from statrl_drake.envs.toy import LinearToyTask
from statrl_drake.policies import GaussianPrior
from statrl_drake.sumie.env import BrushEnv

ENVS = [TabularMDP, BookPendulum, BookMountainCar, ContinuousChainWalk, LinearQuadraticTask,
        LinearToyTask, ModelEnv, DrakeEnv, ModelDiagram, RolloutPool, BrushEnv, TwoJointArm,
        BallBalancing, KheperaNavigation]  # fmt: skip


@pytest.mark.parametrize("cls", ENVS, ids=lambda c: c.__name__)
def test_one_rollout_signature(cls):
    params = inspect.signature(cls.rollout).parameters
    names = list(params)
    assert names[:5] == ["self", "policy", "n_episodes", "horizon", "rng"]
    for keyword in ("initial_states", "param_sampler"):
        assert params[keyword].kind is inspect.Parameter.KEYWORD_ONLY, keyword
        assert params[keyword].default is None


def test_start_states_and_per_episode_parameters_on_a_tabular_task():
    mdp = chain_walk_ch5()
    assert mdp.sample_initial_states(6, np.random.default_rng(0)).shape == (6, 1)

    class IndexPolicy:  # the action is the episode's parameter
        discrete = True
        n_actions = 2

        def sample(self, states, rng):
            raise AssertionError("with a param_sampler the episode's parameters act")

        def sample_with_params(self, states, params):
            return params[:, 0].astype(int)

    prior = GaussianPrior([0.0], 1e-9)
    episodes = mdp.rollout(IndexPolicy(), 4, 3, np.random.default_rng(1), param_sampler=prior)
    assert episodes.policy_params.shape == (4, 1)
    assert np.all(episodes.actions == 0)


class _ParamIndexPolicy:
    """Acts with its parameter: action ``round(theta_0) mod n_actions`` everywhere."""

    discrete = True

    def __init__(self, n_actions):
        self.n_actions, self.params = n_actions, np.zeros(1)

    def sample(self, states, rng):
        return np.full(len(states), int(round(self.params[0])) % self.n_actions)

    def sample_with_params(self, states, params):
        return np.round(params[:, 0]).astype(int) % self.n_actions


@pytest.mark.parametrize("task", [TwoJointArm, KheperaNavigation], ids=lambda c: c.__name__)
def test_robot_tasks_draw_per_episode_parameters(task):
    env = task()

    class Fixed:  # every episode's parameter is 3
        def sample(self, n, rng):
            return np.full((n, 1), 3.0)

    episodes = env.rollout(
        _ParamIndexPolicy(4), 3, 4, np.random.default_rng(0), param_sampler=Fixed()
    )
    assert episodes.policy_params.shape == (3, 1)
    assert np.all(episodes.actions == 3)


def test_robot_tasks_name_what_initial_states_cannot_be():
    with pytest.raises(ValueError, match="sensor reading"):
        KheperaNavigation().rollout(
            _ParamIndexPolicy(4), 1, 2, np.random.default_rng(0), initial_states=np.zeros((1, 8))
        )
    with pytest.raises(ValueError, match="plant.s state"):
        BallBalancing().rollout(
            None, 1, 2, np.random.default_rng(0), initial_states=np.zeros((1, 4))
        )
    arm = TwoJointArm()
    start = arm.states_deg[5]
    episodes = arm.rollout(
        _ParamIndexPolicy(4), 2, 3, np.random.default_rng(0), initial_states=start
    )
    np.testing.assert_array_equal(episodes.states[:, 0], [start, start])


class _NaNAfterFirst:
    """Gives ``value`` for the first episode, NaN after."""

    def __init__(self, value):
        self.value, self.calls = np.asarray(value, dtype=float), 0

    def sample(self, n, rng):
        self.calls += 1
        return np.full((n, self.value.size), self.value if self.calls == 1 else np.nan)


def test_a_failed_draw_on_a_robot_task_keeps_the_finished_episodes():
    from statrl_drake.drake.ball_balancing import book_policy
    from statrl_drake.drake.env import InvalidSampleError

    rng = np.random.default_rng(0)
    with pytest.raises(InvalidSampleError, match="episode 1") as caught:
        KheperaNavigation().rollout(
            _ParamIndexPolicy(4), 3, 4, rng, param_sampler=_NaNAfterFirst([2.0])
        )
    assert caught.value.episode == 1 and caught.value.episodes.n_episodes == 1
    assert np.all(caught.value.episodes.actions == 2)
    policy = book_policy()
    with pytest.raises(InvalidSampleError, match="episode 1") as caught:
        BallBalancing().rollout(policy, 2, 2, rng, param_sampler=_NaNAfterFirst(policy.params))
    assert caught.value.episodes.n_episodes == 1


BATCHED = [LinearToyTask, LinearQuadraticTask, ContinuousChainWalk]


@pytest.mark.parametrize("cls", BATCHED, ids=lambda c: c.__name__)
def test_batched_tasks_roll_out_through_their_step_and_episode_rewards(cls):
    """rollout.BatchedEnv: the rows of a rollout are the task's own step and rewards."""
    from statrl_drake.features import LinearStateFeatures
    from statrl_drake.policies import DeterministicLinearPolicy
    from statrl_drake.rollout import BatchedEnv

    env = cls()
    assert isinstance(env, BatchedEnv)
    policy = DeterministicLinearPolicy(LinearStateFeatures(1), theta=[-0.3])
    ep = env.rollout(policy, 4, 5, np.random.default_rng(3), initial_states=np.full(4, 2.0))
    # Replay the draws: one noise draw per step, no draw for a deterministic policy.
    rng = np.random.default_rng(3)
    s = np.full((4, 1), 2.0)
    for t in range(5):
        a = policy.sample(s)
        a = a if env.clip_actions is None else env.clip_actions(a)
        np.testing.assert_array_equal(ep.actions[:, t], a)
        s = env.step(s, a, rng)
        np.testing.assert_array_equal(ep.states[:, t + 1], s)
    np.testing.assert_array_equal(ep.rewards, env.episode_rewards(ep.states, ep.actions))
    assert ep.logp_behavior is None  # a deterministic policy has no density


def test_batched_task_defaults_and_errors():
    from statrl_drake.features import LinearStateFeatures
    from statrl_drake.policies import DeterministicLinearPolicy

    policy = DeterministicLinearPolicy(LinearStateFeatures(1), theta=[0.0])
    chain = ContinuousChainWalk(horizon=7)
    assert chain.rollout(policy, 2, None, np.random.default_rng(0)).horizon == 7
    with pytest.raises(ValueError, match="horizon must be a positive integer, got None"):
        LinearToyTask().rollout(policy, 2, None, np.random.default_rng(0))
    unstable = DeterministicLinearPolicy(LinearStateFeatures(1), theta=[1e200])
    with pytest.raises(FloatingPointError, match="the state overflowed"):
        with np.errstate(over="ignore", invalid="ignore"):
            LinearQuadraticTask().rollout(unstable, 2, 4, np.random.default_rng(0))
