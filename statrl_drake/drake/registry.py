"""The registry of the Drake robot tasks: each task registers itself where it is defined.

A task is a :class:`~statrl_drake.drake.env.DrakeEnv` subclass built on one scenario file,
or a :class:`RobotTask` (a task whose scenario has a section the rollout engine does not
run: a kinematic robot, an observer of its own), registered with :func:`register_task`::

    @register_task("cartpole")
    class CartPoleSwingUp(ScenarioTask):
        ...

What a task cannot do is said by its class, for the code and the tests that go over
:data:`TASKS`: :attr:`RobotTask.gym_control_loop` (``False``: no Gymnasium env),
``reward_unavailable`` (why it has no reward on observations, or ``None``).

:data:`TASKS` (name -> class) is derived from the registrations, so every registered task
is listed by :func:`statrl_drake.drake.make_env` and covered by the tests that go over
``TASKS`` (scenario, Gymnasium, recording). Importing :mod:`statrl_drake.drake.tasks`
imports every module of the package that defines a task.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from statrl_drake.drake.env import DrakeEnv
from statrl_drake.drake.scenario import Scenario, ScenarioError, load_scenario
from statrl_drake.rollout import CheckedRollout

__all__ = [
    "TASKS",
    "Replay",
    "RobotTask",
    "ScenarioTask",
    "register_task",
    "task_class",
    "unregister_task",
]

TASKS: dict[str, type] = {}
"""Task name -> its class (a :class:`DrakeEnv` or a :class:`RobotTask`), in registration
order."""


@dataclass
class Replay:
    """One episode as a Meshcat recording replays it (:func:`statrl_drake.drake.meshcat.record`).

    Attributes
    ----------
    times:
        ``(F,)`` times of the frames [s].
    states:
        ``(F, nx)`` plant states ``[q; v]`` or ``(F, nq)`` positions of the scenario's plant.
    scenario:
        The scenario whose plant (:func:`~statrl_drake.drake.plant.add_plant`) is drawn.
    publish_period:
        The visualiser's period [s].
    view:
        Optional ``view(meshcat)``: camera, 2-D mode, grid (called before the frames).
    on_frame:
        Optional ``on_frame(meshcat, k, t)`` after frame ``k`` at time ``t`` (a scrolling
        track's tick marks).
    """

    times: np.ndarray
    states: np.ndarray
    scenario: Scenario
    publish_period: float
    view: Callable | None = None
    on_frame: Callable | None = None


class RobotTask(CheckedRollout):
    """A registered task that its own class runs, not the rollout engine: a scenario with a
    kinematic section (``differential_drive``, ``grid``) or an observer of its own
    (``ball_on_tray``). It offers the Env protocol's rollout and spaces, and says what it
    cannot do.

    Subclasses set :attr:`scenario_name`, :attr:`reward_unavailable_reason`,
    :attr:`gym_control_loop`, and implement ``run_episodes`` (what the Env protocol's
    ``rollout``, :class:`~statrl_drake.rollout.CheckedRollout`, runs once it has checked its
    arguments; a task that cannot start from given observations refuses ``initial_states``
    there, :meth:`check_initial_states`), :meth:`sample_initial_states`, :meth:`gym_env`
    (when it has a control loop) and :meth:`replay`.
    """

    scenario_name: str = ""
    gym_control_loop: bool = True
    """Whether the task steps as a Gymnasium env (:meth:`gym_env`); ``False`` for a task
    with no control loop to step (a table of moves)."""
    reward_unavailable_reason: str | None = None
    """Why the task has no reward ``r(s, a, s')`` on observations (``None``: it has one)."""
    initial_states_unavailable_reason: str | None = None
    """Why ``rollout`` cannot start from given observations (``initial_states``), e.g. an
    observation that does not determine the plant's state; ``None``: it can."""
    scenario: Scenario

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def reward_unavailable(self) -> str | None:
        """As :attr:`DrakeEnv.reward_unavailable <statrl_drake.drake.env.DrakeEnv>`: why this
        task has no reward on observations, or ``None``."""
        if self.reward_unavailable_reason is None:
            return None
        return (
            f"{self.scenario.origin}: {type(self).__name__}: "
            f"{self.reward_unavailable_reason}; this task has no reward r(s, a, s') on "
            "observations, so it cannot be learned with a transition model"
        )

    def check_initial_states(self, initial_states) -> None:
        """A :class:`ValueError` if ``initial_states`` is given to a task that cannot start
        from observations (:attr:`initial_states_unavailable_reason`)."""
        why = self.initial_states_unavailable_reason
        if initial_states is not None and why is not None:
            raise ValueError(
                f"{type(self).__name__} does not start from given observations "
                f"(initial_states): {why}"
            )

    @property
    def default_horizon(self) -> int:
        """The episode length of ``rollout(..., horizon=None)``: the scenario's."""
        return self.horizon

    def reward(self, states, actions, next_states) -> np.ndarray:
        """The reward on observations; a :class:`ScenarioError` saying why there is none."""
        raise ScenarioError(self.reward_unavailable or f"{type(self).__name__}.reward")

    def model_env(self, model):
        """A learned model's env needs :meth:`reward`; see :attr:`reward_unavailable`."""
        raise ScenarioError(self.reward_unavailable or f"{type(self).__name__}.model_env")

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, ds)`` observations of start states."""
        raise NotImplementedError

    def gym_env(self, max_episode_steps: int | None = -1):
        """The task as a ``gymnasium.Env`` (:func:`statrl_drake.drake.gym.make_gym_env`)."""
        raise NotImplementedError(f"{type(self).__name__} has no Gymnasium control loop")

    def replay(self, policy, seed: int, horizon: int | None, params, frame_period: float) -> Replay:
        """One episode of ``policy`` for a Meshcat recording."""
        raise NotImplementedError


class ScenarioTask(DrakeEnv):
    """A :class:`DrakeEnv` whose default scenario is ``systems/<scenario_name>.yaml``."""

    scenario_name: str = ""
    recording_scroll_joint: str | None = None
    """An unbounded slider that Meshcat recordings hold at 0, scrolling the track under it
    (:func:`statrl_drake.drake.meshcat.record`); None for tasks that stay in view."""

    def __init__(self, scenario: Scenario | str | os.PathLike | None = None, **kwargs) -> None:
        super().__init__(
            load_scenario(self.scenario_name) if scenario is None else scenario, **kwargs
        )


def register_task(name: str) -> Callable[[type], type]:
    """Class decorator: add a :class:`DrakeEnv` or :class:`RobotTask` subclass to
    :data:`TASKS` under ``name``.

    Its ``scenario_name`` defaults to ``name``; a name already taken by another class is a
    ``ValueError``.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"a task name must be a non-empty string, got {name!r}")

    def decorate(cls: type) -> type:
        if not (isinstance(cls, type) and issubclass(cls, DrakeEnv | RobotTask)):
            raise TypeError(
                f"register_task({name!r}) needs a DrakeEnv or RobotTask subclass, got {cls!r}"
            )
        known = TASKS.get(name)
        if known is not None and known.__qualname__ != cls.__qualname__:
            raise ValueError(f"task {name!r} is already registered by {known.__qualname__}")
        if not getattr(cls, "scenario_name", ""):
            cls.scenario_name = name
        TASKS[name] = cls
        return cls

    return decorate


def unregister_task(name: str) -> None:
    """Remove ``name`` from :data:`TASKS` (for tests and plug-ins)."""
    TASKS.pop(name, None)


def task_class(scenario: Scenario) -> type:
    """The class that runs ``scenario``: its ``task`` (a key of :data:`TASKS`), else the task
    named like the scenario, else the rollout engine :class:`DrakeEnv`."""
    if scenario.task:
        if scenario.task not in TASKS:
            raise ScenarioError(
                f"{scenario.origin}: task: unknown task {scenario.task!r}; registered: "
                f"{sorted(TASKS)}"
            )
        return TASKS[scenario.task]
    return TASKS.get(scenario.name, DrakeEnv)
