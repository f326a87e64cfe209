# Ball balancing with a 7-DOF arm hanging from the ceiling, Sugiyama (2015) section 8.3.
# The book gives the tray radius, the two controlled joints, the 0.2 s planning period, the
# 2 ms PD cycle, the reward, the start range of the ball, T = 20; the arm, the ball, the PD
# gains and the gravity compensation are choices documented in models/urdf/wam_tray.urdf,
# models/urdf/tray_ball.urdf and statrl_drake.drake.ball_balancing.BallBalancing.
name: ball_balancing
description: >-
  A WAM-sized 7-DOF arm mounted upside down carries a circular tray (radius 0.24 m) with a
  ball rolling on it; two joints (wrist roll, elbow pitch) follow target angles set every
  0.2 s by one policy per tray axis, tracked by a PD controller at 2 ms; the other five
  joints are fixed. Reward exp(-(5 x'^2 + xdot'^2 + a^2) / (2 (0.24/2)^2)) per axis.
source: Sugiyama (2015), Statistical Reinforcement Learning, section 8.3
task: ball_balancing
plant:
  kind: multibody
  directives:
  - add_model:
      name: arm
      file: package://statrl_drake_models/wam_tray.urdf
  - add_weld:
      parent: world
      child: arm::base
      X_PC:
        translation: [0.0, 0.0, 2.0]
  - add_model:
      name: ball
      file: package://statrl_drake_models/tray_ball.urdf
  # The book's control cycle: a discrete plant at 2 ms, contact by Drake's default discrete
  # solver (SAP, lagged approximation) with point contact between ball and tray. A ball at
  # rest on the level tray stays at rest, and on a 0.05 rad tilt it rolls 0.1755 m in 1 s
  # against the rolling sphere's 5/7 g sin(theta) t^2 / 2 = 0.1751 m (tested).
  time_step: 0.002
  # "All the remaining joints are fixed": welded at the nominal pose.
  fixed_joints:
    base_yaw: 0.0
    shoulder_pitch: 0.0
    upper_arm_twist: 0.0
    wrist_pitch: 0.0
    flange_yaw: 0.0
  gravity: [0.0, 0.0, -9.81]
# Action order: the roll subsystem (wrist roll) first, then the pitch subsystem (elbow).
# Gains [N m/rad, N m s/rad]: critically damped (zeta ~ 1.0-1.2) at about 60 rad/s for the
# links they move (0.016 and 0.29 kg m^2 about the joint axes).
actuators:
- {joint: wrist_roll, pd: {kp: 60.0, kd: 2.0}}
- {joint: elbow_pitch, pd: {kp: 1000.0, kd: 40.0}}
control_period: 0.2
horizon: 20
# Target angles [rad] relative to the nominal pose (tray level), passed as they are (the
# URDF's joint limits of +-1.5 rad stop the arm); the box is their range for random actions
# and Gymnasium's action space.
actions:
  kind: box
  low: [-1.5, -1.5]
  high: [1.5, 1.5]
  clip: false
# The observation (x_roll, xdot_roll, x_pitch, xdot_pitch): the ball in the tray's frame.
ball_on_tray:
  tray_frame: tray
  ball_body: ball
  ball_radius: 0.02
  tray_radius: 0.24
  ball_start: [-0.05, 0.05]
  # Orientation of x_pitch: 1 along the tray's +x axis (a positive elbow angle rolls the
  # ball toward +x_pitch, a positive wrist angle toward -x_roll); -1 gives both axes the
  # roll axis' convention.
  pitch_axis_sign: 1.0
  gravity_compensation: true
# The book's a_t + u adot_t as printed; "continuous" is a_{t-1} + u adot_t.
target_interpolator:
  interpolation: book
# Per axis exp(-(wp x'^2 + wv xdot'^2 + wa a^2) / (2 width^2)), 0 from the fall on.
reward:
  name: ball_on_tray
  params: {position_weight: 5.0, velocity_weight: 1.0, action_weight: 1.0, width: 0.12}
