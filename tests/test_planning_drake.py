"""The planners in Drake: the PlannerSystem in a diagram, the oracle on the humanoid."""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from statrl_drake.drake.model_plant import ModelPlant
from statrl_drake.envs.continuous_chain import ContinuousChainWalk
from statrl_drake.model_based import ModelEnv, UniformBoxPolicy
from statrl_drake.planning import CEMPlanner, DrakeStepModel, MPPIPlanner
from statrl_drake.planning.mpc import PlannerSystem, RecedingHorizonPolicy


def test_planner_system_in_a_diagram_acts_as_the_planner_called_directly():
    task = ContinuousChainWalk("bimodal")
    env = ModelEnv.like(task, task.true_model())
    planner = MPPIPlanner([-5.0], [5.0], horizon=4, population=30, iterations=2, n_samples=2)
    builder = DiagramBuilder()
    plant = builder.AddSystem(ModelPlant(env, 1, 1, 1, period=1.0))
    system = builder.AddSystem(PlannerSystem(planner, env, observation_size=1, control_period=1.0))
    assert system.get_input_port().get_name() == "observation"
    assert system.get_output_port().get_name() == "command"
    builder.Connect(plant.get_output_port(0), system.get_input_port())
    builder.Connect(system.get_output_port(), plant.get_input_port(0))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    steps = 6
    for _episode in range(2):  # a rewound simulator starts without the warm start
        context.SetTime(0.0)
        plant.set_states(context, np.array([[1.5]]))
        plant.reseed(11)
        system.rng = np.random.default_rng(7)
        system.clear_record()
        simulator.Initialize()
        simulator.AdvanceTo(steps - 0.5)
        _, _, commands = system.record()
        # the same decisions by hand
        direct = RecedingHorizonPolicy(planner, env)
        rng_plan, rng_plant = np.random.default_rng(7), np.random.default_rng(11)
        s, actions = np.array([[1.5]]), []
        for _ in range(steps):
            a = direct.sample(s, rng_plan)
            actions.append(a[0])
            s = env.step(s, a, rng_plant)
        np.testing.assert_array_equal(commands, np.array(actions))
    assert system.stats.decisions == 2 * steps


def test_oracle_planner_on_the_humanoid_beats_random_targets():
    """CEM on the task's own Drake plant (its actuator noise included) against uniformly
    random targets, 20 decisions (1 s) of the noisy 2-joint reach, 3 episodes each."""
    from statrl_drake.experiments._humanoid10 import task_env

    env = task_env("humanoid_2dof_noisy")
    model_env = env.model_env(DrakeStepModel(env))
    planner = CEMPlanner(env.action_low, env.action_high, horizon=5, population=20, elites=4,
                         iterations=2, gamma=0.9)  # fmt: skip
    policy = RecedingHorizonPolicy(planner, model_env)
    planned = env.rollout(policy, 3, 20, np.random.default_rng(0)).returns(0.9)
    rand = UniformBoxPolicy(env.action_low, env.action_high)
    random = env.rollout(rand, 3, 20, np.random.default_rng(0)).returns(0.9)
    assert planned.min() > random.max(), (planned, random)
    # the engine's copies share the counters; one more: its probe of the policy
    assert policy.stats.decisions == 61


def test_drake_step_model_follows_the_real_plant():
    """Without noise draws mattering on average: one-step predictions from the robot's own
    transitions have the real next states' mean (the noise is the task's)."""
    from statrl_drake.experiments._humanoid10 import task_env

    env = task_env("humanoid_2dof_noisy")
    rand = UniformBoxPolicy(env.action_low, env.action_high)
    ep = env.rollout(rand, 4, 10, np.random.default_rng(3))
    X = np.concatenate([ep.states[:, :-1].reshape(-1, 4), ep.actions.reshape(-1, 2)], axis=1)
    model = DrakeStepModel(env)
    pred = np.mean([model.sample(X, np.random.default_rng(k)) for k in range(8)], axis=0)
    real = ep.states[:, 1:].reshape(-1, 4)
    move = np.abs(real - ep.states[:, :-1].reshape(-1, 4)).mean(axis=0)
    assert np.all(np.abs(pred - real).mean(axis=0) < 0.25 * move)


def test_planning_chain_plans_the_same_on_the_drake_plant():
    import dataclasses

    from statrl_drake.experiments import planning_chain

    base = planning_chain.Config(methods=("cem_exact", "mppi_lscde"), variants=("bimodal",))
    base = base.quick()
    numpy_run = planning_chain.run_trial(base, 3)["bimodal"]
    drake_run = planning_chain.run_trial(dataclasses.replace(base, plan_path="drake"), 3)
    for method in base.methods:
        assert numpy_run[method]["return"] == drake_run["bimodal"][method]["return"]
        assert numpy_run[method]["model_return"] == drake_run["bimodal"][method]["model_return"]
