# A robot the package does not ship: the acrobot that comes with pydrake
# (share/drake/examples/acrobot/Acrobot.urdf: two 1 kg links, 1 m and 2 m, the elbow driven),
# written as a user would. Raise the first link and keep the second in line with it.
#   statrl run own_robot --set scenario=examples/scenarios/pydrake_acrobot.yaml
name: pydrake_acrobot
description: >-
  Drake's example acrobot (pydrake's share/drake/examples/acrobot), elbow torque within 8 N m.
  Observation (theta1, theta2, theta1dot, theta2dot); theta1 = 0 hanging down, in [-pi, pi);
  theta2 relative to the first link, in [-pi, pi).
source: pydrake's examples/acrobot/Acrobot.urdf
plant:
  kind: multibody
  directives:
  - add_model:
      name: acrobot
      file: package://drake/examples/acrobot/Acrobot.urdf
  # The URDF welds its base to the world itself.
  time_step: 0.0
  gravity: [0.0, 0.0, -9.81]
simulator:
  integration_scheme: runge_kutta3
  accuracy: 1.0e-3
  max_step_size: 0.05
  use_error_control: true
control_period: 0.05
horizon: 100
actuators:
- joint: elbow
observation:
# Both angles wrapped to [-pi, pi): the cut sits at the top, which random torques rarely
# reach (a cut at the bottom, where most random-action data lie, splits every swing through
# it and costs a learned model dearly).
- {joint: shoulder, quantity: position, units: rad, wrap: minus_pi_to_pi}
- {joint: elbow, quantity: position, units: rad, wrap: minus_pi_to_pi}
- {joint: shoulder, quantity: velocity, units: rad}
- {joint: elbow, quantity: velocity, units: rad}
actions:
  kind: box
  low: [-8.0]
  high: [8.0]
initial_state:
- joint: shoulder
  position: [0.0, 6.283185307179586]
  velocity: [-1.0, 1.0]
- joint: elbow
  position: [-0.5, 0.5]
  velocity: [-1.0, 1.0]
# -(theta1 - pi)^2 - 0.5 theta2^2: 0 upright and straight.
# theta1^2 - 0.5 theta2^2: the first link's squared angle from hanging (largest, pi^2, upright,
# and continuous there: theta1 = -pi and +pi are the same pose) with the second link kept in
# line. A negative weight makes the quadratic a reward for distance from its target.
reward:
  name: quadratic
  params: {weight_0: -1.0, target_0: 0.0, weight_1: 0.5}
limits:
  state_bounds:
  - {joint: shoulder, quantity: velocity, bounds: [-200.0, 200.0]}
  - {joint: elbow, quantity: velocity, bounds: [-200.0, 200.0]}
