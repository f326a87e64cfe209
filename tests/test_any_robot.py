"""Any scenario is a complete model-based task: its reward on observations equals the
engine's, and M-PGPE and CEM-MPC run on it with no task-specific code. Covers every
registered task (TASKS, the test suite's own among them), every DrakeEnv scenario in
systems/, and the scenarios written for pydrake's own example models."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from statrl_drake.density import LSCDE
from statrl_drake.drake import DrakeEnv, ScenarioError, load_scenario
from statrl_drake.drake.scenario import systems_dir
from statrl_drake.drake.tasks import TASKS, make_env
from statrl_drake.model_based import UniformBoxPolicy, m_pgpe
from statrl_drake.planning import CEMPlanner, ModelEnvReturns, RecedingHorizonPolicy
from statrl_drake.policies import GaussianPrior, UniformPolicy

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
# Scenario files of the other schemas (the Khepera arenas, ball balancing, the kinematic arm).
OTHER_SCHEMAS = ("khepera", "ball_balancing", "two_joint_arm")
SCENARIOS = sorted(p for p in systems_dir().glob("*.yaml") if not p.stem.startswith(OTHER_SCHEMAS))
PYDRAKE = sorted(EXAMPLES.glob("pydrake_*.yaml"))


def _random(env):
    return UniformPolicy(env.n_actions) if env.discrete else UniformBoxPolicy(
        env.action_low, env.action_high
    )  # fmt: skip


def _flat(env, episodes):
    n = episodes.n_episodes * episodes.horizon
    a = episodes.actions.reshape(n, -1)
    return (episodes.states[:, :-1].reshape(n, -1), a[:, 0] if env.discrete else a,
            episodes.states[:, 1:].reshape(n, -1))  # fmt: skip


@pytest.mark.parametrize("name", list(TASKS))
def test_the_reward_on_observations_is_the_engines(name):
    env = make_env(name)
    if env.reward_unavailable is not None:
        with pytest.raises(ScenarioError, match="cannot be learned with a transition model"):
            env.reward(*_flat(env, env.rollout(_random(env), 1, 2, np.random.default_rng(0))))
        return
    episodes = env.rollout(_random(env), 3, min(env.horizon, 25), np.random.default_rng(4))
    r = env.reward(*_flat(env, episodes)).reshape(episodes.rewards.shape)
    np.testing.assert_allclose(r, episodes.rewards, rtol=0, atol=1e-9)
    # Random actions may never reach a rewarded state (the mountain car's goal): compare on
    # plant states spread over the whole space too.
    rng = np.random.default_rng(5)
    pairs = env._probe.default_state + rng.normal(0.0, 1.5, (200, 2, env.plant_state_dim))
    if env.discrete:
        actions = rng.integers(0, env.n_actions, 200)
        commands = env.action_values[actions]
    else:
        actions = rng.uniform(env.action_low, env.action_high, (200, env.action_dim))
        commands = actions
    engine = env.compute_rewards(pairs, commands[:, None], actions[:, None])[:, 0]
    obs = env.observe(pairs)
    np.testing.assert_allclose(env.reward(obs[:, 0], actions, obs[:, 1]), engine, atol=1e-9)
    assert np.ptp(engine) > 0  # a comparison of something that varies
    starts = env.sample_initial_states(4, np.random.default_rng(1))
    assert starts.shape == (4, env.state_dim)
    assert np.all(starts >= env.state_low) and np.all(starts <= env.state_high)


@pytest.mark.parametrize("path", SCENARIOS + PYDRAKE, ids=lambda p: p.stem)
def test_m_pgpe_and_cem_mpc_run_on_every_scenario(path):
    """A tiny M-PGPE run and one CEM-MPC episode on the scenario file alone (a discrete
    action set as its box)."""
    scenario = load_scenario(path)
    env = TASKS.get(scenario.name, DrakeEnv)(scenario.with_box_actions())
    rng = np.random.default_rng(0)
    from statrl_drake.features import ConstantFeature, FeatureConcat, LinearStateFeatures
    from statrl_drake.policies import DeterministicLinearPolicy

    policy = DeterministicLinearPolicy(
        FeatureConcat([LinearStateFeatures(env.state_dim), ConstantFeature()]), env.action_dim
    )
    prior = GaussianPrior(np.zeros(policy.n_params), 0.1)
    model = LSCDE(n_centers=10, random_state=0)
    if env.reward_unavailable is not None:  # ball batting's carry needs the free ball
        with pytest.raises(ScenarioError, match="transition model"):
            m_pgpe(env, model, policy, prior, budget_episodes=2, n_iterations=1,
                   n_artificial=3, n_baseline=3, horizon=3, gamma=0.9, learning_rate=0.1,
                   rng=rng, test_episodes=1)  # fmt: skip
        return
    result = m_pgpe(env, model, policy, prior, budget_episodes=2, n_iterations=2,
                    n_artificial=4, n_baseline=4, horizon=4, gamma=0.9, learning_rate=0.1,
                    rng=rng, test_episodes=1)  # fmt: skip
    assert np.all(np.isfinite(result.test_returns)) and result.test_returns.shape == (3,)
    x = np.zeros((2, env.state_dim + env.action_dim))
    assert result.model.sample(x, np.random.default_rng(0)).shape == (2, env.state_dim)
    planner = CEMPlanner(env.action_low, env.action_high, horizon=2, population=6, elites=2,
                         iterations=1)  # fmt: skip
    mpc = RecedingHorizonPolicy(planner, ModelEnvReturns(env.model_env(result.model)))
    episodes = env.rollout(mpc, 1, 3, np.random.default_rng(1))
    assert np.all(np.isfinite(episodes.rewards)) and mpc.stats.plans >= 3
    assert np.all((episodes.actions >= env.action_low) & (episodes.actions <= env.action_high))


def test_a_reward_reading_an_unobserved_joint_is_refused_at_load_naming_the_entry(tmp_path):
    text = (EXAMPLES / "pydrake_acrobot.yaml").read_text()
    # Drop the elbow angle from the observation: the quadratic reward reads it (weight_1).
    cut = text.replace(
        "- {joint: elbow, quantity: position, units: rad, wrap: minus_pi_to_pi}\n", ""
    )
    path = tmp_path / "acrobot_without_elbow.yaml"
    path.write_text(cut)
    # The observation has 3 entries now, so weight_1 weighs the shoulder's velocity; the
    # height reward of the book's acrobot reads both angles by index:
    with pytest.raises(ScenarioError, match="acrobot_without_elbow.yaml"):
        bad = load_scenario(path)
        bad.reward.name, bad.reward.params = "acrobot_height", {"theta2_index": 5.0}
        DrakeEnv(bad)
    # A reward by joint name: the humanoid's hand position needs the shoulder roll.
    humanoid = load_scenario("humanoid_2dof")
    humanoid.plant.fixed_joints.pop("right_shoulder_roll")
    with pytest.raises(ScenarioError, match=r"add `- \{joint: right_shoulder_roll"):
        DrakeEnv(humanoid)


def test_a_wrapped_angle_drawn_by_a_model_is_wrapped_back():
    env = DrakeEnv(EXAMPLES / "pydrake_pendulum.yaml")

    class Past2Pi:
        def sample(self, x, rng):
            return x[:, :2] + np.array([7.0, 0.0])  # one turn and a bit further

    sim = env.model_env(Past2Pi())
    s = np.array([[1.0, 0.0]])
    np.testing.assert_allclose(sim.step(s, np.zeros((1, 1)), None), [[8.0 - 2 * np.pi, 0.0]])


def test_own_robot_quick_on_a_scenario_written_in_a_temporary_directory(tmp_path):
    from statrl_drake.runner import run_experiment

    scenario = tmp_path / "my_pendulum.yaml"
    scenario.write_text((EXAMPLES / "pydrake_pendulum.yaml").read_text())
    out = tmp_path / "run"
    run_experiment("own_robot", out_dir=out, quick=True, progress=False,
                   overrides={"scenario": str(scenario)})  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["curve_mean"]) == {"m_pgpe", "cem", "mppi", "pgpe"}
    assert len(summary["model_curve_mean"]) == len(summary["curve_mean"]["m_pgpe"])
    assert summary["actions_converted_to_box"] is False
    assert np.isfinite(summary["model_heldout_loglik_mean"])
    for name in ("own_robot.png", "own_robot-m_pgpe.html", "own_robot-cem.html",
                 "own_robot-model.npz", "own_robot-policy.npz"):  # fmt: skip
        assert (out / name).is_file(), name
    import statrl_drake as srl

    policy = srl.load(out / "own_robot-policy.npz")
    assert policy.sample(np.zeros((1, 2))).shape == (1, 1)


def test_the_test_suites_own_task_is_registered():
    assert "test_pydrake_pendulum" in TASKS
    assert make_env("test_pydrake_pendulum").name == "pydrake_pendulum"
