"""Rollouts that go wrong end in a RolloutError that carries the finished episodes.

Every test here runs under an alarm: a rollout that does not stop fails the test instead of
hanging the suite.
"""

from __future__ import annotations

import dataclasses
import pickle
import signal
import time

import numpy as np
import pytest

from statrl_drake.drake.env import DrakeEnv, InvalidActionError, RolloutError, SimulationDiverged
from statrl_drake.drake.scenario import (
    Limits,
    ScenarioError,
    StateBound,
    load_scenario,
    systems_dir,
)
from statrl_drake.drake.tasks import make_env
from statrl_drake.policies import UniformPolicy
from statrl_drake.rollout import FunctionSampler


@pytest.fixture(autouse=True)
def alarm():
    def fail(signum, frame):
        raise TimeoutError("the rollout did not stop within 60 s")

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(60)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def _spinning_start(env: DrakeEnv, speed: float = 1e5, from_episode: int = 1):
    """An initial-state sampler whose episodes from ``from_episode`` on spin the pole."""
    calls = {"n": 0}

    def sample(rng):
        x = env.sample_initial_plant_state(rng)
        if calls["n"] >= from_episode:
            x[env.plant_state_names.index("pole_hinge_v")] = speed
        calls["n"] += 1
        return x

    return FunctionSampler(sample)


def _cartpole(limits: Limits | None = None, **kwargs) -> DrakeEnv:
    scenario = load_scenario("cartpole")
    if limits is not None:
        scenario = dataclasses.replace(scenario, limits=limits)
    return DrakeEnv(scenario, **kwargs)


def _spun_rollout(
    env: DrakeEnv, n_episodes: int, horizon: int, within: float, from_episode: int = 1
) -> SimulationDiverged:
    """The error of a rollout whose episodes from ``from_episode`` on start with the pole
    spinning, which must stop within ``within`` seconds (a hang guard, not a speed test)."""
    start = time.perf_counter()
    with pytest.raises(SimulationDiverged) as info:
        env.rollout(
            UniformPolicy(3),
            n_episodes,
            horizon,
            np.random.default_rng(0),
            initial_state_sampler=_spinning_start(env, from_episode=from_episode),
        )
    assert time.perf_counter() - start < within
    return info.value


def test_an_extreme_start_state_is_outside_the_cartpole_bounds_and_stops_at_once():
    err = _spun_rollout(make_env("cartpole"), 3, 20, within=5)
    assert isinstance(err, RolloutError)
    assert err.episode == 1 and err.episodes is not None and err.episodes.n_episodes == 1
    assert "pole_hinge" in str(err) and "velocity" in str(err) and "state_bounds" in str(err)


def test_the_step_budget_stops_an_integrator_that_shrinks_its_steps():
    env = _cartpole(Limits(state_bounds=[]), max_steps_per_period=20)
    err = _spun_rollout(env, 2, 10, within=5)
    assert err.episode == 1 and err.episodes.n_episodes == 1
    assert "200 simulator steps" in str(err) and "max_steps_per_period" in str(err)


def test_the_default_budget_stops_an_unbounded_scenario_in_seconds():
    env = _cartpole(Limits(state_bounds=[]))
    assert env.max_steps_per_period == Limits().max_steps_per_period
    _spun_rollout(env, 1, 3, within=30, from_episode=0)


def test_a_state_leaving_its_bounds_mid_episode_names_the_time():
    bound = StateBound(joint="cart_slider", quantity="position", bounds=[-0.2, 0.2])
    env = _cartpole(Limits(state_bounds=[bound]))
    always_push = UniformPolicy(3)
    always_push.sample = lambda states, rng: np.zeros(len(states), dtype=np.int64)
    with pytest.raises(SimulationDiverged) as info:
        env.rollout(always_push, 2, 30, np.random.default_rng(0))
    err = info.value
    assert err.episode == 0 and err.episodes is None
    assert "cart_slider position" in str(err) and 0 < err.time <= 3.0


def test_ordinary_episodes_stay_inside_the_scenario_bounds():
    for name in ("cartpole", "acrobot", "mountain_car"):
        env = make_env(name)
        episodes = env.rollout(UniformPolicy(3), 3, None, np.random.default_rng(1))
        assert episodes.n_episodes == 3


class _NanAfter(UniformPolicy):
    """Uniform actions, then NaN from decision ``after`` on (counted over the rollout)."""

    def __init__(self, n_actions: int, after: int) -> None:
        super().__init__(n_actions)
        self.after, self.calls = after, 0

    def sample(self, states, rng):
        self.calls += 1
        actions = super().sample(states, rng)
        return np.full(len(states), np.nan) if self.calls > self.after else actions


def test_a_nan_discrete_action_is_an_invalid_action_error_carrying_the_finished_episodes():
    env = make_env("cartpole")
    with pytest.raises(InvalidActionError) as info:
        env.rollout(_NanAfter(3, after=25), 3, 10, np.random.default_rng(0))
    err = info.value
    assert isinstance(err, RolloutError) and isinstance(err, ValueError)
    assert err.episode == 2 and err.episodes.n_episodes == 2
    assert "episode 2" in str(err) and err.time == pytest.approx(0.5)


class _NanBox:
    """A box policy for the 2-joint humanoid that returns NaN from decision ``after`` on."""

    n_params = 0
    params = np.zeros(0)
    discrete = False
    stochastic = False

    def __init__(self, action_dim: int, after: int) -> None:
        self.action_dim, self.after, self.calls = action_dim, after, 0

    def sample(self, states, rng):
        self.calls += 1
        value = np.nan if self.calls > self.after else 0.0
        return np.full((len(states), self.action_dim), value)


@pytest.mark.parametrize("after", [15, 19])  # mid-episode, and the episode's last decision
def test_a_nan_box_action_is_an_invalid_action_error(after):
    env = make_env("humanoid_2dof")
    with pytest.raises(InvalidActionError) as info:
        env.rollout(_NanBox(env.action_dim, after), 3, 10, np.random.default_rng(0))
    err = info.value
    assert err.episode == 1 and err.episodes.n_episodes == 1
    assert "finite" in str(err)


def test_a_policy_raising_mid_rollout_keeps_the_finished_episodes():
    class Breaks(UniformPolicy):
        calls = 0

        def sample(self, states, rng):
            type(self).calls += 1
            if type(self).calls > 12:
                raise IndexError("the policy's own bug")
            return super().sample(states, rng)

    env = make_env("cartpole")
    with pytest.raises(RolloutError) as info:
        env.rollout(Breaks(3), 3, 5, np.random.default_rng(0))
    assert info.value.episodes.n_episodes == 2
    assert isinstance(info.value.__cause__, IndexError)


def test_rollout_errors_survive_pickling_with_their_episodes():
    env = make_env("cartpole")
    with pytest.raises(SimulationDiverged) as info:
        env.rollout(
            UniformPolicy(3),
            2,
            5,
            np.random.default_rng(0),
            initial_state_sampler=_spinning_start(env),
        )
    copy = pickle.loads(pickle.dumps(info.value))
    assert type(copy) is SimulationDiverged and str(copy) == str(info.value)
    assert copy.episode == 1 and copy.time == info.value.time
    np.testing.assert_array_equal(copy.episodes.states, info.value.episodes.states)


@pytest.mark.parametrize(
    "limits, field",
    [
        ("limits: {max_steps_per_period: 0}", "limits.max_steps_per_period"),
        ("limits: {max_steps_per_period: 2.5}", "limits.max_steps_per_period"),
        (
            "limits: {state_bounds: [{joint: pole_hinge, quantity: speed, bounds: [-1, 1]}]}",
            "limits.state_bounds[0].quantity",
        ),
        (
            "limits: {state_bounds: [{joint: pole_hinge, bounds: [1, -1]}]}",
            "limits.state_bounds[0].bounds",
        ),
        ("limits: {state_bounds: [{joint: pole, bounds: [-1, 1]}]}", "limits.state_bounds[0]"),
    ],
)
def test_bad_limits_name_the_field(tmp_path, limits, field):
    text = (systems_dir() / "cartpole.yaml").read_text()
    text = text.split("\nlimits:")[0]  # the file's own limits, if any, replaced
    path = tmp_path / "cartpole_limits.yaml"
    path.write_text(text + "\n" + limits + "\n")
    with pytest.raises(ScenarioError) as info:
        DrakeEnv(path)
    assert field in str(info.value) and str(path) in str(info.value)


def test_max_steps_per_period_argument_is_checked():
    with pytest.raises(ValueError, match="max_steps_per_period"):
        make_env("cartpole", max_steps_per_period=0)
