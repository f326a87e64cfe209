"""Every Drake task as a Gymnasium environment: :func:`make_gym_env`, the one factory.

A task run by the rollout engine (a :class:`~statrl_drake.drake.env.DrakeEnv`) becomes a
``pydrake.gym.DrakeGymEnv`` as described below; a registered
:class:`~statrl_drake.drake.registry.RobotTask` builds its own env through its ``gym_env``
method (the Khepera steps its kinematic moves, ball balancing its own diagram), and one
whose class says ``gym_control_loop = False`` (the arm's table of moves) has none. The
time limit is applied here for all of them.

``make_gym_env("cartpole")`` builds the task's plant with an action input (an index for a
discrete action set, a vector for a box) and its observation output, wired by
:func:`~statrl_drake.drake.diagram.add_task` as in the rollout engine, and hands them with
the task's reward to :class:`pydrake.gym.DrakeGymEnv` with ``time_step`` = the control
period. The episode horizon is applied by Gymnasium's ``TimeLimit`` wrapper (truncation, as the
horizon is not part of the task).

A step is the rollout engine's step: the reward is the task's own
:meth:`~statrl_drake.drake.env.DrakeEnv.compute_rewards` of the plant states at the decision
instant and after it (the humanoid reaching tasks' control cost needs the angles at the
decision instant), and a task with actuator noise (``*_noisy``) adds a draw of its mixture to
the clipped action, from the episode's generator, while the reward sees the clipped action.
Exploration noise (``actions.noise_std``) is the agent's business and is not added.

An action that is not finite, not an index of the action set, or of the wrong shape raises
``ValueError`` (``DrakeGymEnv`` would end the episode as truncated with reward 0).

Gymnasium is an optional dependency (``pip install statrl_drake[gym]``); it is imported
only here, when an env is made.

Notes on ``DrakeGymEnv`` (pydrake 1.51):

- its ``info_handler`` is never called (a typo in its constructor), so none is passed and
  ``info`` is always ``{}``;
- ``reset_handler`` is called as ``reset_handler(simulator, context, seed)`` after the
  simulator was initialised and the context set to defaults; the handler here samples the
  scenario's initial state with ``np.random.default_rng(seed)`` (continuing its own stream
  when ``seed`` is ``None``) and re-initialises the integrator, so a seed fixes an episode;
- its ``step`` advances to the current time plus ``time_step`` (a float sum that drifts off
  the engine's grid of physics steps) and turns any ``RuntimeError`` into ``truncated=True``
  with reward 0; the env here overrides ``step``: decision ``k`` ends at ``k * period``,
  and only a failure of the simulator itself is still read as truncation (with a warning).
"""

from __future__ import annotations

import os
import warnings

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorStatus
from pydrake.systems.framework import DiagramBuilder

from statrl_drake.drake.diagram import ACTION_INPUT, add_task
from statrl_drake.drake.env import DrakeEnv
from statrl_drake.drake.episode import fresh_integrator
from statrl_drake.drake.registry import TASKS, RobotTask, task_class
from statrl_drake.drake.scenario import Scenario, load_scenario

__all__ = ["make_gym_env"]


def _import_gymnasium():
    try:
        import gymnasium
    except ImportError as err:  # pragma: no cover - depends on the installation
        raise ImportError(
            "make_gym_env needs gymnasium, an optional dependency: "
            "pip install 'statrl_drake[gym]' (or pip install gymnasium)"
        ) from err
    return gymnasium


def make_gym_env(
    task: str | os.PathLike | Scenario | DrakeEnv | RobotTask,
    *,
    max_episode_steps: int | None = -1,
    render_mode: str | None = None,
    **options,
):
    """A ``gymnasium.Env`` of a Drake task.

    Parameters
    ----------
    task:
        A task name (a key of :data:`~statrl_drake.drake.tasks.TASKS`: ``cartpole``,
        ``humanoid_2dof``, ``khepera``, ``ball_balancing``, ...), a scenario file or name in
        ``systems/``, a :class:`Scenario` (run by its ``task``, or the task named like it,
        e.g. the humanoid reaching reward), or a task object (its scenario and reward are
        used).
    max_episode_steps:
        Truncate after this many steps; ``-1`` (default) uses the scenario's horizon,
        ``None`` returns the bare ``DrakeGymEnv`` without a time limit.
    render_mode:
        Passed to ``DrakeGymEnv`` (``None``: no rendering).
    options:
        Options of a :class:`~statrl_drake.drake.registry.RobotTask`'s ``gym_env`` (the
        Khepera's ``fixed_start``, ``terminate_on_collision``); none for a DrakeEnv.

    Returns
    -------
    gymnasium.Env
        ``Discrete(m)`` or ``Box`` actions, ``Box`` observations (float64, bounded where the
        scenario wraps an angle), rewards from the task's reward.

    Raises
    ------
    ValueError
        From ``step``, for an action that is not finite, not an index of the action set,
        or of the wrong shape; at once, for a task without a Gymnasium control loop.
    """
    gym = _import_gymnasium()
    env = _task_env(task)
    if isinstance(env, RobotTask):
        if not env.gym_control_loop:
            raise ValueError(
                f"{env.name}: {type(env).__name__} has no Gymnasium control loop "
                "(gym_control_loop is False)"
            )
        return _time_limited(gym, env.gym_env(gym, **options), env.horizon, max_episode_steps)
    if options:
        raise TypeError(f"make_gym_env: {env.name} takes no options, got {sorted(options)}")
    return _time_limited(gym, _drake_gym_env(gym, env, render_mode), env.horizon,
                         max_episode_steps)  # fmt: skip


def _time_limited(gym, env, horizon: int, max_episode_steps: int | None):
    if max_episode_steps is None:
        return env
    steps = horizon if max_episode_steps == -1 else int(max_episode_steps)
    return gym.wrappers.TimeLimit(env, max_episode_steps=steps)


def _drake_gym_env(gym, env: DrakeEnv, render_mode):
    """The ``DrakeGymEnv`` of a task run by the rollout engine (see the module docstring)."""
    from pydrake.gym import DrakeGymEnv

    scenario = env.scenario
    builder = DiagramBuilder()
    parts = add_task(builder, env, ACTION_INPUT, observation=True)
    handle = parts.handle
    if env.discrete:
        action_space = gym.spaces.Discrete(env.n_actions)
    else:
        action_space = gym.spaces.Box(env.action_low, env.action_high, dtype=np.float64)
    builder.ExportInput(parts.driver.get_input_port(), "action")
    builder.ExportOutput(parts.observation, "observation")
    builder.ExportOutput(handle.state_port, "state")
    builder.ExportOutput(parts.command, "command")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator, simulator)

    low, high = env.observer.bounds()
    observation_space = gym.spaces.Box(low, high, dtype=np.float64)
    state_port = diagram.GetOutputPort("state")
    command_port = diagram.GetOutputPort("command")
    noise = env.actuator_noise
    # The episode's generator (initial state, then actuator noise) and the step in progress.
    stream = {"rng": np.random.default_rng()}
    step = {}

    def reward(system, context) -> float:
        after = np.asarray(state_port.Eval(context), dtype=float)
        command = step["command"]
        if command is None:  # without actuator noise the reward sees the applied command
            command = np.asarray(command_port.Eval(context), dtype=float)
        states = np.stack([step["before"], after])[None]
        return float(env.compute_rewards(states, command[None, None])[0, 0])

    def reset_handler(sim, context, seed) -> None:
        if seed is not None:
            stream["rng"] = np.random.default_rng(seed)
        handle.set_state(context, env.sample_initial_plant_state(stream["rng"]))
        context.SetTime(0.0)
        fresh_integrator(sim, scenario)
        sim.Initialize()

    period = scenario.control_period

    class TaskGymEnv(DrakeGymEnv):
        """``DrakeGymEnv`` with the engine's step: the action checked, the decision state
        recorded for the reward, actuator noise added, and decision ``k`` at ``k * period``
        (adding ``period`` to the time drifts off the engine's grid of physics steps)."""

        def step(self, action):
            action = _checked_action(env, action)
            context = self.simulator.get_mutable_context()
            step["before"] = np.array(state_port.Eval(context))
            step["command"] = None
            if noise is not None:
                clipped = np.clip(action, env.action_low, env.action_high)
                step["command"] = clipped
                action = clipped + _mixture_draw(noise, stream["rng"], env.action_dim)
            k = round(context.get_time() / period) + 1
            self.action_port.FixValue(context, action)
            previous = self.observation_port.Eval(context)
            try:
                status = self.simulator.AdvanceTo(k * period)
            except RuntimeError as err:  # DrakeGymEnv's reading of a failed integrator
                warnings.warn(
                    f"{env.name}: the simulation failed, episode truncated: {err}", stacklevel=2
                )
                return previous, 0.0, False, True, {}
            observation = self.observation_port.Eval(context)
            done = status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
            return observation, self.reward(diagram, context), done, False, {}

    gym_env = TaskGymEnv(
        simulator=simulator,
        time_step=scenario.control_period,
        action_space=action_space,
        observation_space=observation_space,
        reward=reward,
        action_port_id="action",
        observation_port_id="observation",
        render_mode=render_mode,
        reset_handler=reset_handler,
    )
    return gym_env


def _task_env(task) -> DrakeEnv | RobotTask:
    """The env of ``task``; a scenario gets the class that runs it
    (:func:`~statrl_drake.drake.registry.task_class`: its ``task``, or the task named like
    it, whose rewards may need more than a plain :class:`DrakeEnv` computes)."""
    import statrl_drake.drake.tasks  # noqa: F401 - registers the tasks

    if isinstance(task, DrakeEnv | RobotTask):
        return task
    if isinstance(task, str) and task in TASKS:
        return TASKS[task]()
    scenario = task if isinstance(task, Scenario) else load_scenario(task)
    return task_class(scenario)(scenario)


def _checked_action(env: DrakeEnv, action) -> np.ndarray | int:
    """The action as the diagram's port takes it; ``ValueError`` if it is not one."""
    a = np.asarray(action)
    if env.discrete:
        value = a.reshape(-1)[0] if a.size == 1 else None
        if (
            value is None
            or a.dtype.kind not in "iuf"
            or not np.isfinite(value)
            or value != round(float(value))
            or not 0 <= value < env.n_actions
        ):
            raise ValueError(
                f"{env.name}: action {action!r} is outside the action set "
                f"{{0, ..., {env.n_actions - 1}}} (an integer index)"
            )
        return int(value)
    if a.shape != (env.action_dim,) or a.dtype.kind not in "iuf":
        raise ValueError(
            f"{env.name}: action {action!r} has shape {a.shape}, expected ({env.action_dim},)"
        )
    a = a.astype(float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{env.name}: action {a} is not finite")
    return a


def _mixture_draw(noise, rng: np.random.Generator, size: int) -> np.ndarray:
    """``size`` draws of the actuator-noise mixture ``(weights, means, stds)``: one uniform
    for each component choice, then one standard normal each (the engine's order)."""
    weights, means, stds = noise
    cum = np.cumsum(weights)
    k = np.minimum(np.searchsorted(cum, rng.random(size), side="right"), cum.size - 1)
    return means[k] + stds[k] * rng.standard_normal(size)
