"""The registry of the Drake robot tasks: each task registers itself where it is defined.

A task is a :class:`~statrl_drake.drake.env.DrakeEnv` subclass built on one scenario file,
registered with :func:`register_task`::

    @register_task("cartpole")
    class CartPoleSwingUp(ScenarioTask):
        ...

:data:`TASKS` (name -> class) is derived from the registrations, so every registered task
is listed by :func:`statrl_drake.drake.make_env` and covered by the tests that go over
``TASKS`` (scenario, Gymnasium, recording). Importing :mod:`statrl_drake.drake.tasks`
imports every module of the package that defines a task.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from statrl_drake.drake.env import DrakeEnv
from statrl_drake.drake.scenario import Scenario, load_scenario

__all__ = ["TASKS", "ScenarioTask", "register_task", "unregister_task"]

TASKS: dict[str, type[DrakeEnv]] = {}
"""Task name -> its :class:`DrakeEnv` class, in registration order."""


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


def register_task(name: str) -> Callable[[type[DrakeEnv]], type[DrakeEnv]]:
    """Class decorator: add a :class:`DrakeEnv` subclass to :data:`TASKS` under ``name``.

    Its ``scenario_name`` defaults to ``name``; a name already taken by another class is a
    ``ValueError``.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"a task name must be a non-empty string, got {name!r}")

    def decorate(cls: type[DrakeEnv]) -> type[DrakeEnv]:
        if not (isinstance(cls, type) and issubclass(cls, DrakeEnv)):
            raise TypeError(f"register_task({name!r}) needs a DrakeEnv subclass, got {cls!r}")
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
