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
    from statrl_drake.drake.registry import RobotTask

    env = make_env(name)
    if isinstance(env, RobotTask) and env.reward_unavailable is None:
        # a task its own class runs (the arm's table of moves): its reward on observations
        # is the rollout's, and there is no plant state to compare on
        episodes = env.rollout(_random(env), 3, 10, np.random.default_rng(4))
        r = env.reward(*_flat(env, episodes)).reshape(episodes.rewards.shape)
        np.testing.assert_allclose(r, episodes.rewards, rtol=0, atol=1e-9)
        assert env.sample_initial_states(4, np.random.default_rng(1)).shape[0] == 4
        return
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
    pairs = env.plant_handle.default_state + rng.normal(0.0, 1.5, (200, 2, env.plant_state_dim))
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


def _pendulum_policies(env):
    from statrl_drake.features import ConstantFeature, FeatureConcat, LinearStateFeatures
    from statrl_drake.policies import GaussianLinearPolicy

    features = FeatureConcat([LinearStateFeatures(env.state_dim), ConstantFeature()])
    return features, GaussianLinearPolicy(features, env.action_dim, sigma=0.5)


def test_the_model_free_learners_run_on_a_users_scenario():
    """REINFORCE, RWR and PGPE on pydrake's pendulum from its scenario file alone, and LSPI
    on the same robot with a discrete action set written into the scenario."""
    from statrl_drake.features import (
        ConstantFeature,
        FeatureConcat,
        GaussianKernel,
        StateActionCopy,
    )
    from statrl_drake.policies import DeterministicLinearPolicy
    from statrl_drake.search import pgpe, reinforce
    from statrl_drake.search.rwr import rwr
    from statrl_drake.value import policy_iteration

    env = DrakeEnv(EXAMPLES / "pydrake_pendulum.yaml")
    features, gaussian = _pendulum_policies(env)
    common = dict(n_iterations=2, n_episodes=3, horizon=5, gamma=0.9,
                  rng=np.random.default_rng(0), test_episodes=1)  # fmt: skip
    positive = load_scenario(EXAMPLES / "pydrake_pendulum.yaml")
    positive.reward.params["shift"] = 1.0  # RWR's EM bound needs rewards >= 0 (§8.1)
    for result in (
        reinforce(env, gaussian, learning_rate=0.1, **common),
        rwr(DrakeEnv(positive), gaussian, nu=1.0, **common),
        pgpe(
            env,
            DeterministicLinearPolicy(features, 1),
            GaussianPrior(np.zeros(3), 0.5),
            learning_rate=0.1,
            **common,
        ),  # fmt: skip
    ):
        assert result.n_iterations == 2 and np.all(np.isfinite(result.test_returns))
    scenario = load_scenario(EXAMPLES / "pydrake_pendulum.yaml")
    scenario.actions.kind, scenario.actions.values = "discrete", [[-2.5], [0.0], [2.5]]
    discrete = DrakeEnv(scenario)
    data = discrete.rollout(UniformPolicy(3), 4, 10, np.random.default_rng(1))
    centres = np.array([[a, b] for a in (1.0, 3.0, 5.0) for b in (-2.0, 2.0)])
    basis = StateActionCopy(FeatureConcat([GaussianKernel(centres, 1.5), ConstantFeature()]), 3)
    result = policy_iteration(basis, 0.9, episodes=data, max_iterations=2)
    actions = result.policy.sample(data.states[:, 0], np.random.default_rng(2))
    assert actions.shape == (4,) and set(actions.tolist()) <= {0, 1, 2}


def test_the_planner_system_drives_a_users_robot_in_a_diagram():
    """PlannerSystem (the planner as a LeafSystem) drives the robot of a scenario file in a
    diagram of one's own: the task's plant with an action input, the planner on a learned
    model between its observation and that input."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from statrl_drake.drake.diagram import ACTION_INPUT, add_task
    from statrl_drake.model_based import collect_transitions
    from statrl_drake.planning.mpc import PlannerSystem

    env = DrakeEnv(EXAMPLES / "pydrake_pendulum.yaml")
    real = env.rollout(_random(env), 2, 10, np.random.default_rng(0))
    model = LSCDE(n_centers=10, random_state=0).fit(*collect_transitions(real))
    planner = CEMPlanner(env.action_low, env.action_high, horizon=2, population=6, elites=2,
                         iterations=1)  # fmt: skip
    builder = DiagramBuilder()
    parts = add_task(builder, env, ACTION_INPUT, observation=True)
    system = builder.AddSystem(PlannerSystem(planner, env.model_env(model),
                                             observation_size=env.state_dim,
                                             control_period=env.control_period))  # fmt: skip
    builder.Connect(parts.observation, system.get_input_port())
    builder.Connect(system.get_output_port(), parts.driver.get_input_port())
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    parts.handle.set_state(context, env.sample_initial_plant_state(np.random.default_rng(3)))
    system.rng = np.random.default_rng(4)
    simulator.AdvanceTo(4.5 * env.control_period)
    _, _, commands = system.record()
    assert len(commands) == 5 and system.stats.decisions == 5
    assert np.all((commands >= env.action_low) & (commands <= env.action_high))
