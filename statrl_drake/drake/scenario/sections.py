"""The optional sections of a scenario: what a task adds beyond joints, actuators and a
registered reward.

Each is ``None`` (absent) unless the file has it; each checks its own values
(``check(origin)``), while :meth:`~statrl_drake.drake.scenario.Scenario.validate` checks
the sections a task needs together:

- :class:`ArenaSpec` (``plant.arena``): a walled room with obstacles on the world body, and
  :class:`PlanarJointSpec` (``plant.planar_joints``): a body moving in the floor plane;
- :class:`DifferentialDriveSpec` and :class:`InfraredSpec`: a kinematic wheeled robot and its
  sensors (the Khepera of §3.3.2);
- :class:`BallOnTraySpec` and :class:`TargetInterpolatorSpec`: the ball balancing of §8.3;
- :class:`CameraSpec`: an RGB camera observing the plant (the acrobot of §6.3);
- :class:`GridSpec` (with :class:`GridJoint` and :class:`TouchSpec`): a kinematic task on a
  grid of joint angles (the two-joint arm of §3.3.1).
"""

import math
from dataclasses import dataclass, field

from statrl_drake.drake.scenario.checks import (
    INTERPOLATIONS,
    MAX_GRID_POINTS,
    OBSTACLE_SHAPES,
    fail,
    finite,
    positive,
)

__all__ = [
    "ArenaObstacle",
    "ArenaSpec",
    "BallOnTraySpec",
    "CameraSpec",
    "DifferentialDriveSpec",
    "GridJoint",
    "GridSpec",
    "InfraredSpec",
    "PlanarJointSpec",
    "TargetInterpolatorSpec",
    "TouchSpec",
]


@dataclass
class ArenaObstacle:
    """A vertical prism standing on the floor: ``box`` (``size = [lx, ly]``, rotated by
    ``yaw_deg`` about its centre) or ``cylinder`` (``size = [radius]``)."""

    shape: str = "box"
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """``[x, y]`` of its centre [m]."""
    size: list[float] = field(default_factory=lambda: [0.1, 0.1])
    yaw_deg: float = 0.0


@dataclass
class ArenaSpec:
    """A rectangular room ``size = [x, y]`` (interior, centred at the origin), walled, with
    obstacles: collision and visual geometry on the plant's world body."""

    size: list[float] = field(default_factory=lambda: [0.8, 0.8])
    """Interior ``[x, y]`` [m]."""
    wall_thickness: float = 0.02
    wall_height: float = 0.05
    """Height of the walls and the obstacles [m]."""
    obstacles: list[ArenaObstacle] = field(default_factory=list)

    def check(self, origin: str) -> None:
        """Raise :class:`~statrl_drake.drake.scenario.ScenarioError` for a bad value."""
        if len(self.size) != 2:
            fail(origin, "plant.arena.size", f"need [x, y], got {self.size}")
        for k, v in enumerate(self.size):
            positive(origin, f"plant.arena.size[{k}]", v, 1e3)
        positive(origin, "plant.arena.wall_thickness", self.wall_thickness, 1e3)
        positive(origin, "plant.arena.wall_height", self.wall_height, 1e3)
        for k, ob in enumerate(self.obstacles):
            where = f"plant.arena.obstacles[{k}]"
            if ob.shape not in OBSTACLE_SHAPES:
                fail(origin, f"{where}.shape",
                     f"must be one of {OBSTACLE_SHAPES}, got {ob.shape!r}")  # fmt: skip
            want = 2 if ob.shape == "box" else 1
            if len(ob.size) != want:
                fail(origin, f"{where}.size", f"need {want} positive values, got {ob.size}")
            for v in ob.size:
                positive(origin, f"{where}.size", v, 1e3)
            if len(ob.center) != 2 or not all(finite(v) and abs(v) <= 1e3 for v in ob.center):
                fail(origin, f"{where}.center", f"need [x, y], finite, got {ob.center}")
            if not finite(ob.yaw_deg):
                fail(origin, f"{where}.yaw_deg", f"must be finite, got {ob.yaw_deg}")


@dataclass
class PlanarJointSpec:
    """A ``PlanarJoint`` ``(x, y, yaw)`` from the world to a body of the model: a robot
    moving on the floor (its three coordinates are not 1-dof joints)."""

    name: str = ""
    """Name of the joint."""
    body: str = ""
    """The body it moves (its frame), e.g. a mobile robot's ``base_link``."""


@dataclass
class DifferentialDriveSpec:
    """A kinematic two-wheeled robot on a ``plant.planar_joints`` joint: each action is a
    pair ``[left, right]`` of wheel speeds (``actions.values``, encoder pulses per 10 ms),
    integrated exactly along the arc for one control period, with wheel slip and heading
    noise. A move whose end pose or midpoint collides with the arena is refused. The
    task's ``reward`` is ``forward_without_collision`` with ``params`` ``forward`` (a
    forward move, action 0, that did not collide) and ``collision``."""

    joint: str = ""
    """The planar joint the robot moves on (``plant.planar_joints[].name``)."""
    body_radius: float = 0.0275
    """Radius of the robot's body [m]; its rim carries the sensors."""
    wheel_base: float = 0.053
    """Distance between the wheels [m]."""
    pulse_length: float = 8.0e-5
    """Distance one wheel-encoder pulse moves the wheel [m]."""
    wheel_noise: float = 0.1
    """Relative Gaussian noise on each wheel's speed per move (slip)."""
    heading_noise: float = 0.03
    """Gaussian noise on the heading per move [rad]."""
    start: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Fixed start pose ``[x, y, yaw_deg]`` (episodes start at random free poses unless
    asked to start here)."""

    def check(self, origin: str) -> None:
        """Raise :class:`~statrl_drake.drake.scenario.ScenarioError` for a bad value."""
        where = "differential_drive"
        for name in ("body_radius", "wheel_base", "pulse_length"):
            positive(origin, f"{where}.{name}", getattr(self, name), 1e3)
        for name in ("wheel_noise", "heading_noise"):
            value = getattr(self, name)
            if not (finite(value) and 0 <= value <= 1e3):
                fail(origin, f"{where}.{name}", f"must be >= 0, got {value!r}")
        if len(self.start) != 3 or not all(finite(v) for v in self.start):
            fail(origin, f"{where}.start", f"need [x, y, yaw_deg], finite, got {self.start}")


@dataclass
class InfraredSpec:
    """Infrared distance sensors on the rim of a ``differential_drive`` robot: the
    observation. A reading is ``max_value (1 - d / range)^exponent`` for an obstacle at
    distance ``d`` along the sensor's ray (0 beyond the range), plus Gaussian ``noise``
    when the ray hits, rounded and clipped to ``[0, max_value]``."""

    angles_deg: list[float] = field(default_factory=list)
    """Direction of each sensor's ray from the heading [deg], in observation order."""
    height: float = 0.018
    """Height of the rays above the floor [m]."""
    range: float = 0.05
    exponent: float = 2.0
    max_value: float = 1023.0
    noise: float = 40.0

    def check(self, origin: str) -> None:
        """Raise :class:`~statrl_drake.drake.scenario.ScenarioError` for a bad value."""
        if not 1 <= len(self.angles_deg) <= 1024:
            fail(origin, "infrared.angles_deg", "need between 1 and 1024 sensors")
        if not all(finite(v) for v in self.angles_deg):
            fail(origin, "infrared.angles_deg", f"must be finite, got {self.angles_deg}")
        for name in ("range", "exponent", "max_value"):
            positive(origin, f"infrared.{name}", getattr(self, name), 1e6)
        if not (finite(self.noise) and self.noise >= 0):
            fail(origin, "infrared.noise", f"must be >= 0, got {self.noise!r}")
        if not finite(self.height):
            fail(origin, "infrared.height", f"must be finite, got {self.height!r}")


@dataclass
class BallOnTraySpec:
    """The observation of a free ball on a tray: ``(x_roll, xdot_roll, x_pitch,
    xdot_pitch)``, its position and velocity in the tray's frame along the tray's y (roll)
    and x (pitch) axes; the start state places it at rest on the tray."""

    tray_frame: str = "tray"
    """The frame of the tray (origin at the centre of its top surface)."""
    ball_body: str = "ball"
    """The free body of the ball."""
    ball_radius: float = 0.02
    """Radius of the ball's sphere [m] (the start state sets it on the surface)."""
    tray_radius: float = 0.24
    """A ball whose centre is farther from the tray's centre than this has fallen off."""
    ball_start: list[float] = field(default_factory=lambda: [-0.05, 0.05])
    """``[low, high]`` of the uniform start position of the ball on each tray axis [m]."""
    pitch_axis_sign: float = 1.0
    """Orientation of ``x_pitch``: ``+1`` along the tray's +x axis, ``-1`` along -x (see
    :class:`~statrl_drake.drake.ball_balancing.BallBalancing`)."""
    gravity_compensation: bool = True
    """Add the constant torque that cancels gravity on the actuated joints at the nominal
    pose, the ball's weight at the tray's centre included."""

    def check(self, origin: str) -> None:
        """Raise :class:`~statrl_drake.drake.scenario.ScenarioError` for a bad value."""
        where = "ball_on_tray"
        positive(origin, f"{where}.tray_radius", self.tray_radius, 1e3)
        positive(origin, f"{where}.ball_radius", self.ball_radius, 1e3)
        if self.pitch_axis_sign not in (1.0, -1.0):
            fail(origin, f"{where}.pitch_axis_sign",
                 f"must be 1 or -1, got {self.pitch_axis_sign}")  # fmt: skip
        b = self.ball_start
        if len(b) != 2 or not (-self.tray_radius < b[0] <= b[1] < self.tray_radius):
            fail(origin, f"{where}.ball_start", f"must be [low, high] on the tray, got {b}")


@dataclass
class TargetInterpolatorSpec:
    """Target angles interpolated between decisions and tracked by the actuators' PD gains
    (the book's §8.3): ``book`` gives ``a_t + u adot_t``, ``continuous`` gives
    ``a_{t-1} + u adot_t``, with ``adot_t = (a_t - a_{t-1}) / control_period``."""

    interpolation: str = "book"

    def check(self, origin: str) -> None:
        """Raise :class:`~statrl_drake.drake.scenario.ScenarioError` for a bad value."""
        if self.interpolation not in INTERPOLATIONS:
            fail(origin, "target_interpolator.interpolation",
                 f"{self.interpolation!r} is not one of {INTERPOLATIONS}")  # fmt: skip


@dataclass
class CameraSpec:
    """An RGB camera looking along the world's +y axis at the plane of motion, and the
    detector of a red end effector in its images (§6.3)."""

    width: int = 160
    height: int = 120
    """Image size [pixels]."""
    fov_y: float = 0.75
    """Vertical field of view [rad]."""
    distance: float = 2.0
    """Camera to the plane of motion [m]."""
    pixel_noise: float = 12.0
    """Standard deviation of the per-pixel Gaussian noise (0-255 scale)."""
    glare_prob: float = 0.05
    """Probability per frame of a red glare blob."""

    def check(self, origin: str) -> None:
        """Raise :class:`~statrl_drake.drake.scenario.ScenarioError` for a bad value."""
        for name in ("width", "height"):
            value = getattr(self, name)
            if not 16 <= value <= 4096:
                fail(origin, f"camera.{name}", f"must be 16 to 4096 pixels, got {value}")
        if not (finite(self.fov_y) and 0 < self.fov_y < math.pi):
            fail(origin, "camera.fov_y", f"must be in (0, pi), got {self.fov_y}")
        if not (finite(self.distance) and 0.2 < self.distance <= 1e3):
            fail(origin, "camera.distance", f"must be > 0.2 m, got {self.distance}")
        if not (finite(self.pixel_noise) and self.pixel_noise >= 0):
            fail(origin, "camera.pixel_noise", f"must be >= 0, got {self.pixel_noise}")
        if not (finite(self.glare_prob) and 0 <= self.glare_prob <= 1):
            fail(origin, "camera.glare_prob", f"must be in [0, 1], got {self.glare_prob}")


@dataclass
class GridJoint:
    """One joint of a ``grid`` task and its range on the grid [deg]."""

    joint: str = ""
    range_deg: list[float] = field(default_factory=list)
    """``[first, last]`` grid angle [deg], ``last > first``."""


@dataclass
class TouchSpec:
    """The goal of a ``grid`` task: a robot body within ``distance`` of an object body."""

    robot_body: str = ""
    object_body: str = ""
    distance: float = 0.0
    """Largest signed distance [m] that counts as touching (the object is left out of the
    motion's collision checks, so the robot may press into it)."""


@dataclass
class GridSpec:
    """A kinematic task on a grid of joint angles (the arm of §3.3.1): an action moves one
    joint by one grid step up or down; a move leaving the grid or whose swept motion
    collides is refused; reward 1 for a move that touches the object."""

    model_instance: str = ""
    """The robot's model instance (``plant.directives``' ``add_model`` name)."""
    joints: list[GridJoint] = field(default_factory=list)
    step_deg: float = 5.0
    """Grid step [deg]."""
    edge_step_deg: float = 1.0
    """The collision checker tests configurations this far apart along a move [deg]."""
    touch: TouchSpec = field(default_factory=TouchSpec)
    start_deg: list[float] = field(default_factory=list)
    """Fixed start ``A`` (one angle per joint, a grid point); empty: the first free one."""

    def check(self, origin: str) -> None:
        """Raise :class:`~statrl_drake.drake.scenario.ScenarioError` for a bad value."""
        if not self.model_instance:
            fail(origin, "grid.model_instance", "is empty")
        if len(self.joints) != 2:
            fail(origin, "grid.joints", f"a grid task moves two joints, got {len(self.joints)}")
        positive(origin, "grid.step_deg", self.step_deg, 360.0)
        points = 1.0
        for i, joint in enumerate(self.joints):
            where = f"grid.joints[{i}]"
            if not joint.joint:
                fail(origin, f"{where}.joint", "is empty")
            r = joint.range_deg
            if len(r) != 2 or not all(finite(v) for v in r) or not r[1] > r[0]:
                fail(origin, f"{where}.range_deg",
                     f"must be [first, last] with last > first, got {r}")  # fmt: skip
            points *= (r[1] - r[0]) / self.step_deg + 1
        if points > MAX_GRID_POINTS:
            fail(origin, "grid", f"{points:.3g} grid points, more than {MAX_GRID_POINTS}")
        positive(origin, "grid.edge_step_deg", self.edge_step_deg, 360.0)
        if self.step_deg / self.edge_step_deg > 1000:
            fail(origin, "grid.edge_step_deg", f"{self.edge_step_deg} checks a move of "
                 f"{self.step_deg} deg more than 1000 times")  # fmt: skip
        touch = self.touch
        if not (touch.robot_body and touch.object_body):
            fail(origin, "grid.touch", "needs robot_body and object_body")
        if not finite(touch.distance):
            fail(origin, "grid.touch.distance", f"must be finite, got {touch.distance}")
        if self.start_deg and (len(self.start_deg) != len(self.joints)
                               or not all(finite(v) for v in self.start_deg)):  # fmt: skip
            fail(origin, "grid.start_deg",
                 f"need one finite angle per joint, got {self.start_deg}")  # fmt: skip
