"""The ball-batting robot of Sugiyama (2015) §5.3 (Fig. 5.6) on Drake.

A two-link arm swings a bat at a ball resting on a pin; the ball is a free body and every
contact (bat-ball, link-ball, ball-pin) and the joint stops are Drake's discrete contact
model, nothing is scripted. See :class:`BallBatting` for the task's sections and
``models/urdf/ball_batting.urdf`` for the dimensions.
"""

from __future__ import annotations

import math
import os

import numpy as np

from statrl_drake.drake.env import DrakeEnv
from statrl_drake.drake.registry import register_task
from statrl_drake.drake.rewards import StepData, register_reward
from statrl_drake.drake.scenario import Scenario, load_scenario

__all__ = [
    "BALL_RADIUS",
    "BallBatting",
    "ball_batting_features",
    "ballistic_carry",
]

BALL_RADIUS = 0.04
"""Radius of the ball [m] (``models/urdf/batting_ball.urdf``)."""


def ballistic_carry(
    position: np.ndarray,
    velocity: np.ndarray,
    x_start: float,
    ground_height: float = 0.0,
    radius: float = BALL_RADIUS,
    gravity: float = 9.81,
) -> np.ndarray:
    """Horizontal distance from ``x_start`` to where a free ball lands, ``(...,)``.

    ``position``/``velocity`` ``(..., 3)`` are the ball centre's; the ball flies without drag
    until its lowest point touches ``z = ground_height``:
    ``x + vx t*`` with ``z + vz t* - g t*^2 / 2 = ground + radius``. A ball already below
    that level lands where it is.
    """
    p, v = np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)
    height = np.maximum(p[..., 2] - ground_height - radius, 0.0)
    vz = v[..., 2]
    t_land = (vz + np.sqrt(vz**2 + 2.0 * gravity * height)) / gravity
    return p[..., 0] + v[..., 0] * t_land - x_start


@register_reward("ball_carry", observable=False)
def ball_carry(
    data: StepData,
    ground_height: float = 0.0,
    rest_tolerance: float = 0.002,
    rest_speed: float = 0.05,
) -> np.ndarray:
    """The carry reward needs the ball's state, which :class:`StepData` does not hold;
    :meth:`BallBatting.compute_rewards` computes it (build the task with
    ``make_env("ball_batting")``)."""
    raise NotImplementedError(
        "the ball_carry reward needs the ball's state: build the task as "
        "statrl_drake.drake.make_env('ball_batting') (BallBatting), not a plain DrakeEnv"
    )


def ball_batting_features():
    """The book's 110 bases of §5.3: Gaussian kernels (``tau = 3 pi / 2``) at the 54 centres
    ``{0, pi/4} x {-pi, 0, pi} x {-pi/4, 0, pi/4} x {-pi, 0, pi}`` over
    ``(phi1, phi1dot, phi2, phi2dot)`` and a constant, copied over the two actions."""
    from statrl_drake.features import (
        ConstantFeature,
        FeatureConcat,
        GaussianKernel,
        StateActionCopy,
        gaussian_grid_centers,
    )

    pi = math.pi
    centers = gaussian_grid_centers(
        [0.0, pi / 4], [-pi, 0.0, pi], [-pi / 4, 0.0, pi / 4], [-pi, 0.0, pi]
    )
    kernel = GaussianKernel(centers, 3.0 * pi / 2.0)
    return StateActionCopy(FeatureConcat([kernel, ConstantFeature()]), 2)


@register_task("ball_batting")
class BallBatting(DrakeEnv):
    """Ball batting: drive a ball off its pin as far as possible (book §5.3, Fig. 5.6).

    **Observation.** ``(phi1, phi1dot, phi2, phi2dot)`` [rad, rad/s], the book's order:
    shoulder angle in ``[0, pi/4]``, elbow angle (relative to link 1) in ``[-pi/4, pi/4]``,
    0 hanging straight down, positive backwards (away from the ball). The ball's state is
    simulated but not observed (the book's state has none).

    **Action.** Index 0 applies ``(50, -35)`` N m to (shoulder, elbow), index 1
    ``(-50, 10)``; each torque gets Gaussian noise of variance 3 (N m)^2, drawn per decision
    and held for its 10 physics steps.

    **Dynamics.** ``models/urdf/ball_batting.urdf`` and ``batting_ball.urdf`` (dimensions
    chosen here, the book gives none): shoulder at 1.0 m, link 1 0.40 m and 6 kg, the bat
    (link 2) a 0.06 x 0.08 x 0.40 m box of 3 kg, joint damping 0.5 N m s/rad, joint stops at
    the book's ranges; a 0.15 kg ball of radius 0.04 m at rest on a pin, its centre at
    ``(0.10, 0, 0.30)`` m, in front of the hanging arm. A discrete MultibodyPlant with the
    book's 7.5 ms step (SAP, lagged contact approximation); a decision every 10 steps
    (75 ms). Flicking the bat from the start (action 0 only) never reaches the ball;
    swinging only (action 1) taps it off the pin as the shoulder stops (carry about 0.6 m,
    measured at 3 noise seeds); swinging and then flicking at the right moment drives it
    1.7-2.6 m.

    **Reward.** The carry of the ball, paid once, for the transition during which the arm
    first touches it: the horizontal distance from the pin to the landing point on the
    ground (``z = 0``) of a drag-free flight from the ball's state at the end of that
    transition (:func:`ballistic_carry`); 0 for every other transition. "Touched" is read
    from the ball: it has left its rest pose (by more than ``rest_tolerance`` m, or moves
    faster than ``rest_speed`` m/s); only the arm can move it off the pin (tested against
    Drake's contact results). A test checks the ballistic carry against a simulated flight.

    **Start state.** ``(pi/4, 0, 0, 0)``, the ball at rest on the pin.

    **Episode end.** After the horizon (``T = 10`` decisions, 0.75 s); no termination.

    **Source.** Sugiyama (2015), *Statistical Reinforcement Learning*, §5.3.
    """

    scenario_name = "ball_batting"

    def __init__(self, scenario: Scenario | str | os.PathLike | None = None, **kwargs) -> None:
        super().__init__(
            load_scenario(self.scenario_name) if scenario is None else scenario, **kwargs
        )
        plant = self.plant_handle.plant
        ball = plant.GetBodyByName("ball")
        nq = plant.num_positions()
        q0 = ball.floating_positions_start()  # [qw, qx, qy, qz, x, y, z]
        v0 = nq + ball.floating_velocities_start_in_v()  # [wx, wy, wz, vx, vy, vz]
        self.ball_position_index = np.arange(q0 + 4, q0 + 7)
        self.ball_velocity_index = np.arange(v0 + 3, v0 + 6)
        self.ball_rest = self.plant_handle.default_state[self.ball_position_index].copy()
        params = dict(self.scenario.reward.params)
        self.ground_height = float(params.get("ground_height", 0.0))
        self.rest_tolerance = float(params.get("rest_tolerance", 0.002))
        self.rest_speed = float(params.get("rest_speed", 0.05))
        self.gravity = float(-self.scenario.plant.gravity[2])

    def ball_state(self, plant_states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ball centre position and velocity ``(..., 3)`` of plant states ``(..., nx)``."""
        x = np.asarray(plant_states, dtype=float)
        return x[..., self.ball_position_index], x[..., self.ball_velocity_index]

    def ball_at_rest(self, plant_states: np.ndarray) -> np.ndarray:
        """Whether the ball is still in its rest pose on the pin, ``(...,)`` bool."""
        p, v = self.ball_state(plant_states)
        moved = np.linalg.norm(p - self.ball_rest, axis=-1) > self.rest_tolerance
        return ~moved & (np.linalg.norm(v, axis=-1) <= self.rest_speed)

    def carry(self, plant_states: np.ndarray) -> np.ndarray:
        """:func:`ballistic_carry` of the ball in plant states ``(..., nx)``, from the pin."""
        p, v = self.ball_state(plant_states)
        return ballistic_carry(
            p, v, float(self.ball_rest[0]), self.ground_height, BALL_RADIUS, self.gravity
        )

    def compute_rewards(
        self, plant_states: np.ndarray, commands: np.ndarray, actions: np.ndarray | None = None
    ) -> np.ndarray:
        """The carry at the transition that first moves the ball off its rest, else 0."""
        x = np.asarray(plant_states, dtype=float)
        at_rest = self.ball_at_rest(x)
        struck = at_rest[..., :-1] & ~at_rest[..., 1:]
        return np.where(struck, self.carry(x[..., 1:, :]), 0.0)

    def book_features(self):
        """:func:`ball_batting_features`."""
        return ball_batting_features()
