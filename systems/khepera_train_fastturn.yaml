# Variant of khepera_train.yaml with faster rotations: wheels (-12, 12) / (12, -12) pulses per
# 10 ms, 41.5 degrees per 0.2 s move instead of 17 (everything else identical). With it,
# turning away from a wall takes 2-4 moves and beats rocking forward and backward (see
# statrl_drake.experiments.fig3_13).
# Khepera navigation, training arena (Sugiyama 2015, section 3.3.2, fig. 3.11(a); the figure
# is missing, so the arena is our own design, kept fixed). See
# statrl_drake.drake.khepera.KheperaNavigation for the task and the robot settings below.
name: khepera_train_fastturn
description: >-
  Square 0.8 m x 0.8 m walled arena with four obstacles (two boxes, a rotated box and a
  cylinder); the 200 series of 100 random moves that build the graph are collected here.
source: Sugiyama (2015), Statistical Reinforcement Learning, section 3.3.2
task: khepera
plant:
  kind: multibody
  directives:
  - add_model:
      name: khepera
      file: package://statrl_drake_models/khepera.urdf
  # The robot moves in the floor plane: x, y and yaw of its base.
  planar_joints:
  - {name: khepera_planar, body: base_link}
  arena:
    # interior size [x, y] (m); walls of this thickness and height surround it
    size: [0.8, 0.8]
    wall_thickness: 0.02
    wall_height: 0.05
    obstacles:
    - {shape: box, center: [-0.2, 0.18], size: [0.16, 0.10], yaw_deg: 0.0}
    - {shape: box, center: [0.2, -0.15], size: [0.10, 0.24], yaw_deg: 0.0}
    - {shape: cylinder, center: [0.17, 0.22], size: [0.05], yaw_deg: 0.0}
    - {shape: box, center: [-0.18, -0.2], size: [0.12, 0.12], yaw_deg: 30.0}
control_period: 0.2
horizon: 100
gamma: 0.9
differential_drive:
  joint: khepera_planar
  body_radius: 0.0275
  wheel_base: 0.053
  # one wheel-encoder pulse of the Khepera, in m
  pulse_length: 8.0e-5
  # relative Gaussian noise on each wheel's speed per move (slip)
  wheel_noise: 0.1
  # heading noise (rad, Gaussian) per move
  heading_noise: 0.03
  # fixed start pose [x, y, yaw_deg]; the random walks start at uniformly random free poses
  start: [0.0, 0.0, 90.0]
infrared:
  angles_deg: [90.0, 45.0, 10.0, -10.0, -45.0, -90.0, -165.0, 165.0]
  height: 0.018
  # 1023 touching, falling as (1 - d / range)^exponent to 0 at the range (m)
  range: 0.05
  exponent: 2.0
  max_value: 1023.0
  # Gaussian noise (counts) on a reading whose ray hits within the range
  noise: 40.0
actions:
  kind: discrete
  names: [forward, backward, left, right]
  # [left, right] wheel speeds in pulses per 10 ms (10 pulses / 10 ms = 80 mm/s)
  values:
  - [10.0, 10.0]
  - [-10.0, -10.0]
  - [-12.0, 12.0]
  - [12.0, -12.0]
reward:
  name: forward_without_collision
  params: {forward: 1.0, collision: -2.0}
