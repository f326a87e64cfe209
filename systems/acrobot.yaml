# Acrobot, Sugiyama (2015) section 6.3 (the LAPI experiment). Masses, damping and the control
# period are not in the book; see models/urdf/acrobot.urdf and statrl_drake.drake.tasks.Acrobot.
name: acrobot
description: >-
  Two links hanging from a bar at 1.2 m, the shoulder passive, the elbow driven with +50, 0
  or -50 N m; swing the end effector up. Reward from the end-effector height (section 6.3).
source: Sugiyama (2015), Statistical Reinforcement Learning, section 6.3
plant:
  kind: multibody
  directives:
  - add_model:
      name: acrobot
      file: package://statrl_drake_models/acrobot.urdf
  time_step: 0.0
  gravity: [0.0, 0.0, -9.8]
# RK3 with error control at accuracy 1e-3: about 8e-4 worst state error per 0.1 s step
# under random torques, twice as fast as 1e-4 (1e-4 error) and far more accurate than a
# discrete plant at 1 ms (3e-1); see experiments/bench/bench_drake.py.
simulator:
  integration_scheme: runge_kutta3
  accuracy: 1.0e-3
  max_step_size: 0.1
  use_error_control: true
control_period: 0.1
horizon: 150
actuators:
- joint: elbow
observation:
# The book's order (theta1, theta2, theta1dot, theta2dot); angles 0 = hanging down, wrapped
# to [-pi, pi) to match its kernel centres.
- {joint: shoulder, quantity: position, units: rad, wrap: minus_pi_to_pi}
- {joint: elbow, quantity: position, units: rad, wrap: minus_pi_to_pi}
- {joint: shoulder, quantity: velocity, units: rad}
- {joint: elbow, quantity: velocity, units: rad}
actions:
  kind: discrete
  values: [[50.0], [0.0], [-50.0]]
initial_state:
# Not in the book: hanging down, nearly at rest (the classic acrobot start).
- {joint: shoulder, position: [-0.1, 0.1], velocity: [-0.1, 0.1]}
- {joint: elbow, position: [-0.1, 0.1], velocity: [-0.1, 0.1]}
reward:
  name: acrobot_height
  params: {bar_height: 1.2, link1: 0.3, link2: 0.35}
limits:
  # Random and constant torques keep the joint rates under 80 rad/s; far beyond that the
  # state is broken and the error-controlled integrator would take tiny steps to follow it.
  state_bounds:
  - {joint: shoulder, quantity: velocity, bounds: [-1000.0, 1000.0]}
  - {joint: elbow, quantity: velocity, bounds: [-1000.0, 1000.0]}
