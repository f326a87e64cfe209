"""The book's robot tasks on Drake, and :func:`make_env`.

=======================  ==========================================  =============================
name                     class                                       book
=======================  ==========================================  =============================
``cartpole``             :class:`CartPoleSwingUp`                    §4.5.1 (SRPI, Fig. 4.7)
``mountain_car``         :class:`MountainCar`                        §4.5.2 (SRPI, Fig. 4.11)
``acrobot``              :class:`Acrobot`                            §6.3 (LAPI, Fig. 6.6)
``ball_batting``         :class:`~.ball_batting.BallBatting`         §5.3 (active PI, Fig. 5.7)
``humanoid_2dof``        :class:`~.humanoid.HumanoidReach2Dof`       §9.3.3.2 (Figs. 9.6-9.8)
``humanoid_9dof``        :class:`~.humanoid.HumanoidReach9Dof`       §9.3.3.3 (Figs. 9.9-9.10)
``humanoid_4dof``        :class:`~.humanoid.HumanoidReach4Dof`       §11.3.2 (Tables 11.1-11.2)
``humanoid_2dof_noisy``  :class:`~.humanoid.HumanoidReach2DofNoisy`  §10.3.2.2 (Figs. 10.8-10.10)
``humanoid_9dof_noisy``  :class:`~.humanoid.HumanoidReach9DofNoisy`  §10.3.2.3 (Figs. 10.11-10.13)
=======================  ==========================================  =============================

Each is a :class:`~statrl_drake.drake.env.DrakeEnv` on ``systems/<name>.yaml``, registered
where it is defined (:func:`~statrl_drake.drake.registry.register_task`); pass another
scenario (a path or a modified :class:`~statrl_drake.drake.scenario.Scenario`) to vary it.
"""

from __future__ import annotations

import numpy as np

from statrl_drake.drake.ball_batting import BallBatting
from statrl_drake.drake.env import DrakeEnv
from statrl_drake.drake.humanoid import (
    HumanoidReach2Dof,
    HumanoidReach2DofNoisy,
    HumanoidReach4Dof,
    HumanoidReach9Dof,
    HumanoidReach9DofNoisy,
)
from statrl_drake.drake.registry import TASKS, ScenarioTask, register_task
from statrl_drake.drake.rewards import acrobot_end_effector_height

__all__ = [
    "CartPoleSwingUp",
    "MountainCar",
    "Acrobot",
    "BallBatting",
    "HumanoidReach2Dof",
    "HumanoidReach9Dof",
    "HumanoidReach4Dof",
    "HumanoidReach2DofNoisy",
    "HumanoidReach9DofNoisy",
    "TASKS",
    "make_env",
]


@register_task("cartpole")
class CartPoleSwingUp(ScenarioTask):
    """Swing-up inverted pendulum on a cart, a MultibodyPlant (book §4.5.1).

    **Observation.** ``(phi, phidot)``: the pole angle [rad] wrapped to ``[0, 2 pi)``, ``0``
    upright, positive when the pole leans towards ``-x``; its angular velocity [rad/s],
    unbounded. The cart's position and velocity are simulated but not observed (the book's
    state has none); they are in :class:`~statrl_drake.drake.env.RolloutInfo`.

    **Action.** Index ``0, 1, 2`` pushes the cart with ``+50, -50, 0`` N.

    **Dynamics.** ``models/urdf/cartpole.urdf``: an 8 kg cart on an unbounded, frictionless
    prismatic track and a 2 kg uniform pole of length 1 m hinged on it (centre of mass
    ``d = l = 0.5`` m from the hinge, inertia ``w (2l)^2 / 12`` about it), gravity 9.8. The
    pole's angular acceleration of this model *is* the book's expression, with its
    ``4l/3`` the hinge inertia ``(4/3) w l^2`` divided by ``w l`` (tested). Unlike the book,
    which takes one explicit step of ``dt = 0.1`` s, the plant is integrated accurately
    (continuous, RK3 with error control, accuracy 1e-4); the policy still acts every 0.1 s.
    Trajectories therefore differ from :class:`~statrl_drake.envs.classic.BookPendulum`
    by the book's discretisation error, not by the model.

    **Reward.** ``cos(phi')`` of the next observation.

    **Start state.** ``phi ~ U[0, 2 pi)``, ``phidot ~ U[-pi, pi]`` (the book's uniform
    initial density over its state ranges); the cart at rest at ``x = 0``.

    **Episode end.** After the horizon (``T = 100`` steps, 10 s); no termination.

    **Source.** Sugiyama (2015), *Statistical Reinforcement Learning*, §4.5.1.
    """

    scenario_name = "cartpole"
    recording_scroll_joint = "cart_slider"
    """Meshcat recordings keep the cart in view and scroll the track (see ``record``)."""


@register_task("mountain_car")
class MountainCar(ScenarioTask):
    """Mountain car, the book's difference equation as a Drake LeafSystem (§4.5.2).

    **Observation.** ``(x, xdot)`` [m, m/s], in the box ``[-1.2, 0.5] x [-1.5, 1.5]``.

    **Action.** Index ``0, 1, 2`` applies ``+0.2, -0.2, 0`` N.

    **Dynamics.** :class:`~statrl_drake.drake.systems.MountainCarSystem`, a discrete-time
    system with period 0.1 s that calls
    :func:`statrl_drake.envs.classic.mountain_car_step` (``w = 0.2`` kg, ``k = 0.3``, the
    box enforced as the classic task does). States at the control instants equal the
    book's ``s_t`` exactly.

    **Reward.** ``1`` if ``x' >= 0.5`` else ``-0.01``.

    **Start state.** Uniform over the box.

    **Episode end.** After the horizon (``T = 100``); reaching the goal does not end it.

    **Source.** Sugiyama (2015), *Statistical Reinforcement Learning*, §4.5.2.
    """

    scenario_name = "mountain_car"


@register_task("acrobot")
class Acrobot(ScenarioTask):
    """Acrobot: two links under a bar, only the second joint driven (book §6.3).

    **Observation.** ``(theta1, theta2, theta1dot, theta2dot)``: shoulder and elbow angles
    [rad] wrapped to ``[-pi, pi)``, ``0`` hanging straight down, ``theta2`` relative to link
    1; angular velocities [rad/s]. The book's order and its kernel grid's range.

    **Action.** Index ``0, 1, 2`` applies ``+50, 0, -50`` N m at the elbow; the shoulder is
    passive.

    **Dynamics.** ``models/urdf/acrobot.urdf`` with the book's dimensions: links 0.3 m joint
    to joint, the 0.10 m end effector on the tip of link 2 (its centre 0.35 m from the
    elbow, which makes ``y`` span the book's ``[0.55, 1.85]``), bar at 1.2 m. Continuous
    plant, RK3 with error control (accuracy 1e-3: about 8e-4 worst state error per 0.1 s
    step under random torques; the arm's joints often turn at 10-30 rad/s).

    Chosen here, because the book does not give them:

    - *Masses.* Each link a solid aluminium cylinder of the joints' 0.15 m diameter, 14.3
      kg; the end effector an aluminium sphere, 1.41 kg. With the book's ``+-50`` N m a
      light (1 kg) arm spins the elbow at hundreds of rad/s; at these masses the joint
      speeds come closer to the range the book's kernels cover (centres at ``+-pi``
      rad/s, width ``pi``) but not into it: under random torques the shoulder and elbow
      turn at up to 10 and 23 rad/s (90 % quantiles), and 39 % of the states lie outside
      every kernel (``experiments/fig6_6_outliers.py``; the consequence for ``fig6_6`` is
      in its docstring).
    - *Damping.* 1.0 N m s/rad at both joints. The book's model is silent; without any,
      random torques pump energy into the elbow without bound.
    - *Control period.* 0.1 s, the book's ``dt`` of §4.5; in units of the arm's natural
      time ``sqrt(l/g)`` it is close to the 0.2 s of Sutton's acrobot.

    With these, in a numpy model of the same arm, uniformly random torques keep the end
    effector above 1.75 m in about 0.3% of the steps of a 150-step episode, and a
    bang-bang policy tuned by the cross-entropy method in about 11%: the task is reachable
    but needs a learnt policy.

    **Reward.** From the end-effector height ``y = 1.2 - 0.3 cos(theta1) - 0.35
    cos(theta1 + theta2)`` (:func:`~statrl_drake.drake.rewards.acrobot_height_reward`): 10
    above 1.75 m, ``exp(-(y - 1.85)^2 / (2 * 0.2^2))`` on ``(1.5, 1.75]``, 0.001 below. The
    book's noisy camera estimate of ``y`` (outliers) is the experiment's business, not the
    environment's.

    **Start state.** Not in the book: hanging down nearly at rest, each angle and velocity
    ``U[-0.1, 0.1]``.

    **Episode end.** After the horizon (the book trains on 150 steps, tests on 300).

    **Source.** Sugiyama (2015), *Statistical Reinforcement Learning*, §6.3.
    """

    scenario_name = "acrobot"

    def end_effector_height(self, plant_states: np.ndarray) -> np.ndarray:
        """``y`` of plant states ``(..., 4)`` (the formula of the reward)."""
        params = dict(self.scenario.reward.params)  # the reward's params hold the geometry
        x = np.asarray(plant_states, dtype=float)
        q1 = x[..., self.plant_handle.position_index["shoulder"]]
        q2 = x[..., self.plant_handle.position_index["elbow"]]
        return acrobot_end_effector_height(
            q1,
            q2,
            params.get("bar_height", 1.2),
            params.get("link1", 0.3),
            params.get("link2", 0.35),
        )


def make_env(name: str, **kwargs) -> DrakeEnv:
    """The Drake env of a task name (a key of :data:`TASKS`, e.g. ``cartpole``).

    :data:`TASKS` holds every task registered with
    :func:`~statrl_drake.drake.registry.register_task`; a scenario file of one's own needs
    no registration: ``DrakeEnv.from_yaml(path)``.
    """
    if name not in TASKS:
        raise ValueError(f"unknown Drake task {name!r}; available: {sorted(TASKS)}")
    return TASKS[name](**kwargs)


# The tasks their own classes run (kinematic, or with an observer of their own) register
# themselves where they are defined; importing them here makes TASKS complete.
from statrl_drake.drake import arm, ball_balancing, khepera  # noqa: E402, F401  isort: skip
