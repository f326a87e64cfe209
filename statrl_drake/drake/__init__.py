"""Drake glue: scenarios, LeafSystems, the rollout engine, Meshcat recording, Gymnasium.

Build a task's env from its scenario and roll a policy out::

    from statrl_drake.drake import make_env, DrakeEnv
    env = make_env("cartpole")                        # or "mountain_car", "acrobot"
    env = DrakeEnv.from_yaml("systems/cartpole.yaml")  # the same, from the file
    episodes = env.rollout(policy, n_episodes=10, horizon=100, rng=np.random.default_rng(0))

- :mod:`~statrl_drake.drake.scenario`: ``systems/*.yaml`` loaded into typed dataclasses.
- :mod:`~statrl_drake.drake.systems`: PolicySystem, observation map, mountain car, PD.
- :mod:`~statrl_drake.drake.plant`: a scenario's plant, observation map, limits, reward.
- :mod:`~statrl_drake.drake.diagram`: ``add_task``, the one wiring of plant, command source
  (a policy, an action input, a constant) and actuation; ``DrakeEnv.build_diagram(policy)``
  puts a task's robot with a policy into a diagram of your own.
- :mod:`~statrl_drake.drake.env`: DrakeEnv, the rollout engine.
- :mod:`~statrl_drake.drake.pool`: RolloutPool, episodes over worker processes.
- :mod:`~statrl_drake.drake.tasks`: the three book tasks, ``make_env``.
- :mod:`~statrl_drake.drake.model_plant`, :mod:`~statrl_drake.drake.model_rollout`: a learned
  transition model as a stochastic plant, and ModelDiagram, M-PGPE's artificial rollouts.
- :mod:`~statrl_drake.drake.meshcat`: ``record(env, policy, path, seed)`` -> offline HTML.
- :mod:`~statrl_drake.drake.gym`: ``make_gym_env(name)`` (needs the optional gymnasium).
"""

from statrl_drake.drake.diagram import TaskParts
from statrl_drake.drake.env import (
    DrakeEnv,
    RolloutError,
    RolloutInfo,
    SimulationDiverged,
)
from statrl_drake.drake.model_plant import ModelPlant
from statrl_drake.drake.model_rollout import BatchedPolicySystem, ModelDiagram
from statrl_drake.drake.pool import RolloutPool
from statrl_drake.drake.scenario import Scenario, ScenarioError, load_scenario
from statrl_drake.drake.systems import PolicySystem
from statrl_drake.drake.tasks import TASKS, Acrobot, CartPoleSwingUp, MountainCar, make_env

__all__ = [
    "BatchedPolicySystem",
    "DrakeEnv",
    "ModelDiagram",
    "ModelPlant",
    "RolloutError",
    "RolloutInfo",
    "RolloutPool",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "PolicySystem",
    "SimulationDiverged",
    "TASKS",
    "TaskParts",
    "Acrobot",
    "CartPoleSwingUp",
    "MountainCar",
    "make_env",
    "make_gym_env",
    "record",
]


def __getattr__(name: str):
    # Imported on first use: gymnasium is optional, and Meshcat pulls in the viewer.
    if name == "make_gym_env":
        from statrl_drake.drake.gym import make_gym_env

        return make_gym_env
    if name == "record":
        from statrl_drake.drake.meshcat import record

        return record
    raise AttributeError(f"module 'statrl_drake.drake' has no attribute {name!r}")
