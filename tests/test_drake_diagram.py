"""One diagram builder: a task's robot with a policy in a diagram of your own."""

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from statrl_drake.drake import TaskParts
from statrl_drake.drake.diagram import ACTION_INPUT, COMMAND_INPUT, add_task
from statrl_drake.drake.env import fresh_integrator
from statrl_drake.drake.systems import ActionToCommand, PolicySystem
from statrl_drake.drake.tasks import make_env
from statrl_drake.features.base import GaussianKernel, StateActionCopy
from statrl_drake.policies import GaussianLinearPolicy, GibbsPolicy


def _gibbs(env, seed=0):
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-1.0, 1.0, size=(5, env.observation_dim))
    features = StateActionCopy(GaussianKernel(centers, 1.0), env.n_actions)
    return GibbsPolicy(features, rng.normal(size=features.n_features), tau=1.0)


@pytest.mark.parametrize("task", ["cartpole", "mountain_car"])
def test_own_diagram_reproduces_the_engines_episode(task):
    env = make_env(task)
    policy = _gibbs(env)
    seed, horizon = 12345, 25
    _, info = env.rollout_seeded(policy, np.array([seed]), horizon)

    builder = DiagramBuilder()
    parts = env.build_diagram(policy, builder)
    assert isinstance(parts, TaskParts) and parts.diagram is None
    assert isinstance(parts.policy_system, PolicySystem)
    log = builder.AddSystem(VectorLogSink(env.plant_state_dim, env.control_period))
    builder.Connect(parts.handle.state_port, log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(env.scenario.simulator, simulator)
    context = simulator.get_mutable_context()
    # What the engine does per episode: start state, then actions, from the episode's stream.
    episode_rng = np.random.default_rng(seed)
    parts.handle.set_state(context, env.sample_initial_plant_state(episode_rng))
    parts.policy_system.set_params(context, policy.params)
    parts.policy_system.rng = episode_rng
    fresh_integrator(simulator, env.scenario)
    simulator.Initialize()
    simulator.AdvanceTo(horizon * env.control_period)
    states = np.array(log.FindLog(context).data()).T
    np.testing.assert_array_equal(states, info.states[0])


def test_build_diagram_alone_exports_state_and_command():
    env = make_env("cartpole")
    parts = env.build_diagram(_gibbs(env))
    diagram = parts.diagram
    assert diagram is not None
    assert diagram.GetOutputPort("state").size() == env.plant_state_dim
    assert diagram.GetOutputPort("command").size() == env.action_dim
    simulator = Simulator(diagram)
    simulator.AdvanceTo(3 * env.control_period)
    assert len(parts.policy_system.record()[1]) == 3  # at 0, 1, 2 periods, as in the engine


def test_build_diagram_checks_the_policy_first():
    env = make_env("cartpole")
    wrong = GaussianLinearPolicy(GaussianKernel(np.zeros((2, 7)), 1.0), action_dim=1)
    with pytest.raises(ValueError):
        env.build_diagram(wrong)


def test_add_task_drivers():
    env = make_env("acrobot")
    builder = DiagramBuilder()
    parts = add_task(builder, env, ACTION_INPUT, observation=True)
    assert isinstance(parts.driver, ActionToCommand) and parts.observation is not None
    parts = add_task(DiagramBuilder(), env, np.zeros(env.action_dim))
    assert parts.command is not None and parts.policy_system is None
    parts = add_task(DiagramBuilder(), env)
    assert parts.driver is None and parts.command is None
    parts = add_task(DiagramBuilder(), env, COMMAND_INPUT)
    assert parts.driver.get_input_port().size() == env.action_dim
    with pytest.raises(ValueError, match="constant command"):
        add_task(DiagramBuilder(), env, np.zeros(env.action_dim + 1))
    with pytest.raises(ValueError, match="driver"):
        add_task(DiagramBuilder(), env, "joystick")


@pytest.mark.parametrize("task", ["cartpole", "mountain_car"])
def test_a_discrete_decision_event_decides_as_the_unrestricted_one(task):
    # Without plant steps at the control instants both event kinds give the same episode
    # (the engine takes the cheaper discrete one there); a discrete plant keeps unrestricted.
    from statrl_drake.drake.diagram import policy_system_of
    from statrl_drake.drake.plant import add_plant
    from statrl_drake.drake.systems import add_actuation

    env = make_env(task)
    policy = _gibbs(env, seed=2)
    assert policy_system_of(env, policy).update == "discrete"
    logs = []
    for update in ("unrestricted", "discrete"):
        builder = DiagramBuilder()
        handle = add_plant(builder, env.scenario)
        system = builder.AddSystem(
            PolicySystem(
                policy, env.observation_dim, env.control_period,
                action_values=env.action_values, observer=env.observer,
                state_size=env.plant_state_dim, update=update,
            )
        )  # fmt: skip
        builder.Connect(handle.state_port, system.get_input_port())
        command = system.GetOutputPort("command")
        nx = handle.n_state
        builder.Connect(add_actuation(builder, handle.layout, command, handle.state_port, nx),
                        handle.actuation_port)  # fmt: skip
        log = builder.AddSystem(VectorLogSink(nx, env.control_period))
        builder.Connect(handle.state_port, log.get_input_port())
        simulator = Simulator(builder.Build())
        ApplySimulatorConfig(env.scenario.simulator, simulator)
        context = simulator.get_mutable_context()
        handle.set_state(context, env.sample_initial_plant_state(np.random.default_rng(5)))
        system.rng = np.random.default_rng(6)
        fresh_integrator(simulator, env.scenario)
        simulator.Initialize()
        simulator.AdvanceTo(30 * env.control_period)
        logs.append(np.array(log.FindLog(context).data()))
    np.testing.assert_array_equal(logs[0], logs[1])
    humanoid = make_env("humanoid_2dof")  # a discrete MultibodyPlant
    assert humanoid.scenario.plant.time_step > 0
    assert policy_system_of(humanoid, humanoid.linear_policy()).update == "unrestricted"


def test_a_task_with_hooks_is_wired_by_add_task():
    """Ball balancing's own observer and command path come from its add_task hooks: the
    policy reads the ball-on-tray observer, the command goes through the interpolator."""
    from pydrake.systems.framework import DiagramBuilder

    from statrl_drake.drake.ball_balancing import BallBalancing, book_policy
    from statrl_drake.drake.diagram import COMMAND_INPUT, add_task

    task = BallBalancing()
    builder = DiagramBuilder()
    parts = add_task(builder, task, book_policy())
    assert parts.extra["observer"].get_name() == "ball_observer"
    assert parts.extra["interpolator"].get_name() == "interpolator"
    assert parts.driver.get_input_port().size() == 4  # the observation, not the plant state
    builder.Build()
    builder = DiagramBuilder()
    parts = add_task(builder, task, COMMAND_INPUT)
    assert parts.driver.get_input_port().size() == 2  # the target angles
    assert parts.observation.size() == 4
