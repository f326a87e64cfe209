"""Pytest on diagrams: the Drake models against closed forms and the book's equations.

- The cart-pole's pole acceleration equals the book's §4.5.1 expression at every state,
  force and cart velocity; over one control period the plant matches the book's equation
  integrated with a fine step, and differs from the book's single 0.1 s step by its
  discretisation error.
- The mountain car LeafSystem reproduces ``classic.mountain_car_step`` exactly.
- The acrobot without damping or torque conserves energy; its end-effector height formula
  matches the plant's kinematics and spans the book's [0.55, 1.85].
- A PD-controlled revolute joint of known inertia follows the closed-form step response of
  a second-order system.
"""

import copy
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from statrl_drake.drake.env import DrakeEnv, add_plant
from statrl_drake.drake.rewards import acrobot_end_effector_height, acrobot_height_reward
from statrl_drake.drake.scenario import (
    ActionSpec,
    Actuator,
    JointInitial,
    ObservationEntry,
    PdGains,
    PlantSpec,
    RewardSpec,
    Scenario,
    load_scenario,
)
from statrl_drake.drake.tasks import make_env
from statrl_drake.envs.classic import (
    BookMountainCar,
    MountainCarParams,
    PendulumParams,
    mountain_car_step,
    pendulum_step,
)
from statrl_drake.policies import DiscretePolicy, UniformPolicy


class FixedAction(DiscretePolicy):
    """Always the same action index (no parameters)."""

    n_params = 0

    def __init__(self, n_actions: int, index: int) -> None:
        self.n_actions, self.index = n_actions, index

    @property
    def params(self):
        return np.zeros(0)

    @params.setter
    def params(self, value):
        pass

    def probabilities(self, states):
        p = np.zeros((np.atleast_2d(states).shape[0], self.n_actions))
        p[:, self.index] = 1.0
        return p


def _plant_diagram(scenario):
    builder = DiagramBuilder()
    handle = add_plant(builder, scenario)
    builder.ExportInput(handle.actuation_port, "actuation")
    diagram = builder.Build()
    return diagram, handle


# ------------------------------------------------------------------ cart-pole
def test_cartpole_acceleration_is_the_book_equation():
    """phi'' of the MultibodyPlant == the book's expression (the Barto cart-pole model).

    The book's velocity update is ``phidot + dt * f(phi, phidot, a)``, so ``f`` is
    ``pendulum_step(..., dt=1)[:, 1] - phidot``. The cart velocity does not enter (no
    friction), so it is drawn at random too.
    """
    diagram, handle = _plant_diagram(load_scenario("cartpole"))
    context = diagram.CreateDefaultContext()
    plant, plant_context = handle.plant, handle.plant.GetMyMutableContextFromRoot(context)
    rng = np.random.default_rng(0)
    m = 200
    phi = rng.uniform(0, 2 * math.pi, m)
    phidot = rng.uniform(-3 * math.pi, 3 * math.pi, m)
    force = rng.choice([50.0, -50.0, 0.0], m) + rng.normal(0, 20, m)
    iq, iv = handle.position_index["pole_hinge"], handle.velocity_index["pole_hinge"]
    drake_acc = np.empty(m)
    for k in range(m):
        x = np.zeros(4)
        x[handle.position_index["cart_slider"]] = rng.uniform(-5, 5)
        x[handle.velocity_index["cart_slider"]] = rng.uniform(-5, 5)
        x[iq], x[iv] = phi[k], phidot[k]
        plant.SetPositionsAndVelocities(plant_context, x)
        diagram.get_input_port(0).FixValue(context, [force[k]])
        drake_acc[k] = diagram.EvalTimeDerivatives(context).CopyToVector()[iv]
    book = PendulumParams(dt=1.0)
    book_acc = pendulum_step(np.c_[phi, phidot], force, book)[:, 1] - phidot
    np.testing.assert_allclose(drake_acc, book_acc, rtol=1e-12, atol=1e-10)


def test_cartpole_matches_the_book_equation_at_small_steps():
    """Over 0.1 s the plant agrees with the book's map iterated at dt = 1e-4, not at 0.1.

    The book steps once per 0.1 s (semi-implicit Euler); its error per step is what
    separates the Drake trajectory from :class:`BookPendulum`'s.
    """
    env = make_env("cartpole")
    episodes, info = env.rollout_with_info(UniformPolicy(3), 2, 10, np.random.default_rng(1))
    s = episodes.states[:, :-1].reshape(-1, 2)
    s_next = episodes.states[:, 1:].reshape(-1, 2)
    force = info.commands.reshape(-1)
    fine = s.copy()
    for _ in range(1000):
        fine = pendulum_step(fine, force, PendulumParams(dt=1e-4))
    coarse = pendulum_step(s, force, PendulumParams(dt=0.1))

    def angle_gap(a, b):
        return np.abs(np.angle(np.exp(1j * (a - b))))

    fine_gap = max(
        angle_gap(fine[:, 0], s_next[:, 0]).max(), np.abs(fine[:, 1] - s_next[:, 1]).max()
    )
    coarse_gap = max(
        angle_gap(coarse[:, 0], s_next[:, 0]).max(), np.abs(coarse[:, 1] - s_next[:, 1]).max()
    )
    assert fine_gap < 2e-3  # Euler at 1e-4 s: O(1e-4) per unit time, times |phi''| ~ 10
    assert coarse_gap > 10 * fine_gap  # the book's 0.1 s step is much coarser


# --------------------------------------------------------------- mountain car
def test_mountain_car_system_is_the_book_map():
    env = make_env("mountain_car")
    episodes, info = env.rollout_with_info(UniformPolicy(3), 3, 50, np.random.default_rng(2))
    params = MountainCarParams()
    forces = np.asarray(params.forces)[episodes.actions[..., 0]]
    s = episodes.states[:, 0]
    for t in range(episodes.horizon):
        s = mountain_car_step(s, forces[:, t], params)
        np.testing.assert_array_equal(episodes.states[:, t + 1], s)
    np.testing.assert_array_equal(forces, info.commands[..., 0])
    # Same rewards as the batched numpy task on the same transitions.
    book = BookMountainCar()
    np.testing.assert_array_equal(
        episodes.rewards,
        book.reward(None, None, episodes.states[:, 1:].reshape(-1, 2)).reshape(3, 50),
    )


# -------------------------------------------------------------------- acrobot
def _energy(handle, diagram, states):
    context = diagram.CreateDefaultContext()
    plant = handle.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    energy = []
    for x in states:
        plant.SetPositionsAndVelocities(plant_context, x)
        energy.append(
            plant.CalcKineticEnergy(plant_context) + plant.CalcPotentialEnergy(plant_context)
        )
    return np.array(energy)


def test_acrobot_conserves_energy_without_damping_or_torque():
    """Total energy drift over 10 s, relative to the energy above the hanging rest, < 1e-3.

    Continuous plant, RK3 with error control at a tight accuracy, 1e-6 (drift found: 4e-7;
    at the task's own 1e-3 it is about 4e-4, at 1e-4 about 4e-5).
    """
    s = load_scenario("acrobot")
    s.plant.joint_damping = {"shoulder": 0.0, "elbow": 0.0}
    s.simulator.accuracy = 1e-6
    s.initial_state = [
        JointInitial(joint="shoulder", position=[2.0, 2.0], velocity=[1.0, 1.0]),
        JointInitial(joint="elbow", position=[-1.0, -1.0], velocity=[-2.0, -2.0]),
    ]
    env = DrakeEnv(s)
    zero_torque = FixedAction(3, 1)
    assert env.action_values[1, 0] == 0.0
    _, info = env.rollout_with_info(zero_torque, 1, 100, np.random.default_rng(0))
    diagram, handle = _plant_diagram(s)
    energy = _energy(handle, diagram, info.states[0])
    rest = _energy(handle, diagram, [np.zeros(4)])[0]
    drift = np.abs(energy - energy[0]).max() / (energy[0] - rest)
    assert energy[0] - rest > 100.0  # a large swing (J), not a trivial test
    assert drift < 1e-3
    assert drift < 1e-5  # what this integrator achieves (about 4e-7), with a margin
    assert np.abs(info.states[0, :, 2:]).max() > 5.0  # it did move fast


def test_acrobot_end_effector_height_matches_the_plant():
    s = load_scenario("acrobot")
    diagram, handle = _plant_diagram(s)
    plant = handle.plant
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    body = plant.GetBodyByName("end_effector")
    rng = np.random.default_rng(3)
    q = rng.uniform(-math.pi, math.pi, (50, 2))
    heights = []
    for q1, q2 in q:
        x = np.zeros(4)
        x[handle.position_index["shoulder"]] = q1
        x[handle.position_index["elbow"]] = q2
        plant.SetPositionsAndVelocities(plant_context, x)
        heights.append(plant.EvalBodyPoseInWorld(plant_context, body).translation()[2])
    np.testing.assert_allclose(acrobot_end_effector_height(q[:, 0], q[:, 1]), heights, atol=1e-12)
    assert acrobot_end_effector_height(0.0, 0.0) == pytest.approx(0.55)
    assert acrobot_end_effector_height(math.pi, 0.0) == pytest.approx(1.85)


def test_acrobot_reward_pieces():
    y = np.array([0.55, 1.5, 1.6, 1.75, 1.76, 1.85])
    expected = [0.001, 0.001, math.exp(-(0.25**2) / 0.08), math.exp(-(0.1**2) / 0.08), 10, 10]
    np.testing.assert_allclose(acrobot_height_reward(y), expected)


# ------------------------------------------------------------------------- PD
def _pd_scenario(time_step: float) -> Scenario:
    models = Path(__file__).resolve().parents[1] / "models" / "urdf"
    assert (models / "pd_link.urdf").is_file()
    from pydrake.multibody.parsing import AddModel, ModelDirective

    directive = ModelDirective(
        add_model=AddModel(file="package://statrl_drake_models/pd_link.urdf", name="pd_link")
    )
    return Scenario(
        name="pd_link",
        plant=PlantSpec(directives=[directive], time_step=time_step, gravity=[0.0, 0.0, -9.8]),
        control_period=0.1,
        horizon=30,
        actuators=[Actuator(joint="hinge", pd=PdGains(kp=50.0, kd=2.0))],
        observation=[
            ObservationEntry(joint="hinge", quantity="position"),
            ObservationEntry(joint="hinge", quantity="velocity"),
        ],
        actions=ActionSpec(values=[[0.0], [1.0]]),
        initial_state=[JointInitial(joint="hinge")],
        reward=RewardSpec(name="cos_angle"),
    )


def _step_response(t, inertia, kp, kd):
    wn = math.sqrt(kp / inertia)
    zeta = kd / (2.0 * math.sqrt(kp * inertia))
    wd = wn * math.sqrt(1.0 - zeta**2)
    decay = np.exp(-zeta * wn * t)
    return (
        1.0 - decay * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta**2) * np.sin(wd * t)),
        zeta,
        wn,
    )


@pytest.mark.parametrize(("time_step", "tolerance"), [(0.0, 1e-6), (0.001, 5e-3)])
def test_pd_step_response_is_second_order(time_step, tolerance):
    """I q'' = kp (1 - q) - kd q' with I = 0.5, kp = 50, kd = 2: wn = 10, zeta = 0.2.

    Gravity acts along the hinge axis and does no work. The target steps from 0 to 1 rad
    at t = 0 (action 1). Continuous plant (accuracy 1e-8): the closed form to 1e-6 rad
    (found: 2e-9); discrete plant at 1 ms (the PD is sampled once per step): to 5e-3 rad
    (found: 2.9e-3).
    """
    s = _pd_scenario(time_step)
    s.simulator.accuracy = 1e-8
    env = DrakeEnv(s, frame_period=0.005)
    _, info = env.rollout_with_info(FixedAction(2, 1), 1, s.horizon, np.random.default_rng(0))
    times, states = info.frames[0]
    q = states[:, env.plant_handle.position_index["hinge"]]
    expected, zeta, wn = _step_response(times, 0.5, 50.0, 2.0)
    assert np.abs(q - expected).max() < tolerance
    # 2% settling time of the envelope: exp(-zeta wn t) / sqrt(1 - zeta^2) = 0.02.
    settle = -math.log(0.02 * math.sqrt(1.0 - zeta**2)) / (zeta * wn)
    after = times > settle + 0.05
    assert np.abs(q[after] - 1.0).max() < 0.02 + tolerance
    peak = 1.0 + math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))
    assert q.max() == pytest.approx(peak, abs=max(tolerance, 1e-3))


def test_scenario_objects_are_not_shared():
    s = _pd_scenario(0.0)
    t = copy.deepcopy(s)
    t.horizon = 5
    assert DrakeEnv(s).horizon == 30
