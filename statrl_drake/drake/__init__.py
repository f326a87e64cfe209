"""The book's robots on Drake, and any robot a scenario file describes.

A robot task is one scenario file (``systems/*.yaml``, or a file of your own naming a model
Drake can parse) and, where it needs more than the rollout engine, a task class registered
beside its definition. Build a task's env and roll a policy out::

    from statrl_drake.drake import make_env, DrakeEnv
    env = make_env("cartpole")                        # any name in TASKS
    env = DrakeEnv.from_yaml("systems/cartpole.yaml")  # the same, from the file
    episodes = env.rollout(policy, n_episodes=10, horizon=100, rng=np.random.default_rng(0))

Every :class:`DrakeEnv` offers what model-based learning and planning need, in observation
space: ``reward(s, a, s')``, ``sample_initial_states(n, rng)``, the action and observation
boxes and ``model_env(model)``.

Scenarios and the engine:

- :mod:`~statrl_drake.drake.scenario`: the scenario schema (typed dataclasses, with optional
  sections for what a task adds), loading and validation of the YAML files.
- :mod:`~statrl_drake.drake.plant`: a scenario's plant, state layout, observation map, limits.
- :mod:`~statrl_drake.drake.diagram`: ``add_task``, the one wiring of plant, command source
  (a policy, an action input, a constant) and actuation; ``DrakeEnv.build_diagram(policy)``
  puts a task's robot with a policy into a diagram of your own.
- :mod:`~statrl_drake.drake.systems`: PolicySystem, observation map, mountain car, PD.
- :mod:`~statrl_drake.drake.env`: DrakeEnv, the rollout engine; one episode of its diagram
  in :mod:`~statrl_drake.drake.episode`, the reward's view of a transition (plant states or
  observations) in :mod:`~statrl_drake.drake.transitions`, the rollout errors in
  :mod:`~statrl_drake.drake.errors`.
- :mod:`~statrl_drake.drake.rewards`: the registry of vectorised rewards ``r(s, a, s')``.
- :mod:`~statrl_drake.drake.pool`: RolloutPool, episodes over worker processes.

The tasks (:data:`TASKS`, kept by :mod:`~statrl_drake.drake.registry`; ``make_env(name)``):

- :mod:`~statrl_drake.drake.tasks`: cart-pole swing-up and mountain car (§4.5), the acrobot (§6.3).
- :mod:`~statrl_drake.drake.humanoid`: the CB-i humanoid's reaching tasks (§9.3.3, §10.3.2).
- :mod:`~statrl_drake.drake.arm`: the two-joint arm among obstacles on a grid (§3.3.1).
- :mod:`~statrl_drake.drake.khepera`: the Khepera-like robot with infrared sensors (§3.3.2).
- :mod:`~statrl_drake.drake.ball_batting`: the ball-batting robot (§5.3).
- :mod:`~statrl_drake.drake.ball_balancing`: a ball on a tray held by a 7-DOF arm (§8.3).
- :mod:`~statrl_drake.drake.camera`: the acrobot observed by a camera (§6.3).

Learned models and tools:

- :mod:`~statrl_drake.drake.model_plant`, :mod:`~statrl_drake.drake.model_rollout`: a learned
  transition model as a stochastic plant, and ModelDiagram, M-PGPE's artificial rollouts.
- :mod:`~statrl_drake.drake.meshcat`: ``record(env, policy, path, seed)`` -> offline HTML.
- :mod:`~statrl_drake.drake.gym`: ``make_gym_env(name)`` (needs the optional gymnasium).
"""

from statrl_drake.drake.diagram import TaskParts
from statrl_drake.drake.env import DrakeEnv, RolloutInfo
from statrl_drake.drake.errors import RolloutError, SimulationDiverged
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
