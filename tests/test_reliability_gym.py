"""The Gymnasium bridge: every task in systems/ passes check_env and steps like the engine;
an action that is not finite raises instead of ending the episode as truncated."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from statrl_drake.drake.scenario import load_scenario, systems_dir
from statrl_drake.drake.tasks import make_env

gymnasium = pytest.importorskip("gymnasium")

from statrl_drake.drake.gym import make_gym_env  # noqa: E402
from statrl_drake.rollout import FunctionSampler  # noqa: E402

SCENARIOS = sorted(path.stem for path in systems_dir().glob("*.yaml"))


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value")
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")
@pytest.mark.parametrize("name", SCENARIOS)
def test_every_scenario_passes_check_env(name):
    from gymnasium.utils.env_checker import check_env

    from statrl_drake.drake.registry import RobotTask, task_class

    scenario = load_scenario(name)
    cls = task_class(scenario)
    if scenario.grid is not None:  # the arm's table of moves: no control loop to step
        assert issubclass(cls, RobotTask) and not cls.gym_control_loop
    if issubclass(cls, RobotTask) and not cls.gym_control_loop:
        with pytest.raises(ValueError, match="no Gymnasium control loop"):
            make_gym_env(name)
        return
    env = make_gym_env(name, max_episode_steps=None)
    if issubclass(cls, RobotTask):  # its own bridge, stepped against its diagram elsewhere
        check_env(env, skip_render_check=True)
        return
    check_env(env, skip_render_check=True)
    env.reset(seed=0)
    for _ in range(3):
        _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.isfinite(reward) and not truncated and not terminated


@pytest.mark.parametrize("name", ["humanoid_2dof", "humanoid_9dof"])
def test_a_humanoid_step_earns_the_engines_reward(name):
    """The bridge's rewards equal the rollout engine's for the same start and actions."""
    env = make_env(name)
    gym_env = make_gym_env(env, max_episode_steps=None)
    gym_env.reset(seed=3)
    x0 = np.array(
        gym_env.simulator.get_system().GetOutputPort("state").Eval(gym_env.simulator.get_context())
    )
    target = 0.5 * (env.action_low + env.action_high) + 0.1
    rewards = [gym_env.step(target)[1] for _ in range(6)]

    class Constant:
        n_params, params, discrete, stochastic = 0, np.zeros(0), False, False
        action_dim = env.action_dim

        def sample(self, states, rng):
            return np.tile(target, (len(states), 1))

    episodes = env.rollout(
        Constant(),
        1,
        6,
        np.random.default_rng(0),
        initial_state_sampler=FunctionSampler(lambda rng: x0),
    )
    np.testing.assert_allclose(rewards, episodes.rewards[0], rtol=1e-9, atol=1e-12)


def test_a_noisy_task_draws_its_actuator_noise_from_the_reset_seed():
    gym_env = make_gym_env("humanoid_2dof_noisy", max_episode_steps=None)
    quiet = make_gym_env("humanoid_2dof", max_episode_steps=None)

    def run(env, seed):
        env.reset(seed=seed)
        return np.array([env.step(np.array([0.3, 0.6]))[0] for _ in range(5)])

    assert np.array_equal(run(gym_env, 1), run(gym_env, 1))
    assert not np.array_equal(run(gym_env, 1), run(gym_env, 2))
    assert not np.allclose(run(gym_env, 1), run(quiet, 1))


@pytest.mark.parametrize(
    "name, action",
    [
        ("humanoid_2dof", np.array([np.nan, 0.0])),
        ("humanoid_2dof", np.array([0.0, np.inf])),
        ("cartpole", np.nan),
        ("cartpole", 1.5),
    ],
)
def test_an_action_that_is_not_finite_or_not_an_index_raises(name, action):
    env = make_gym_env(name)
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "Calling Done after catching RuntimeError"
        with pytest.raises(ValueError, match="action"):
            env.step(action)


def test_a_box_action_of_the_wrong_shape_raises():
    env = make_gym_env("humanoid_2dof")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))


def test_a_scenario_file_of_a_humanoid_task_gets_the_task_class():
    gym_env = make_gym_env(systems_dir() / "humanoid_2dof.yaml", max_episode_steps=None)
    gym_env.reset(seed=0)
    assert np.isfinite(gym_env.step(np.zeros(2))[1])
