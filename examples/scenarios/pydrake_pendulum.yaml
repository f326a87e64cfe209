# A robot the package does not ship: the simple pendulum that comes with pydrake
# (share/drake/examples/pendulum/Pendulum.urdf: a 1 kg bob 0.5 m below the pin, joint damping
# 0.1 N m s/rad), written as a user would. Swing it up with a torque of at most 2.5 N m,
# half of what holding it level needs, so it has to pump energy.
#   statrl run own_robot --set scenario=examples/scenarios/pydrake_pendulum.yaml
name: pydrake_pendulum
description: >-
  Drake's example pendulum (pydrake's share/drake/examples/pendulum), torque-limited swing-up.
  Observation (theta, thetadot), theta = 0 hanging down, wrapped to [-pi, pi).
source: pydrake's examples/pendulum/Pendulum.urdf
plant:
  kind: multibody
  directives:
  - add_model:
      name: pendulum
      file: package://drake/examples/pendulum/Pendulum.urdf
  # The URDF welds its base to the world itself.
  time_step: 0.0
  gravity: [0.0, 0.0, -9.81]
simulator:
  integration_scheme: runge_kutta3
  accuracy: 1.0e-4
  max_step_size: 0.05
  use_error_control: true
control_period: 0.05
horizon: 100
actuators:
- joint: theta
observation:
# Wrapped to [-pi, pi): the cut sits at the top, which random torques rarely reach. Cut at the
# bottom instead ([0, 2 pi)), where 40 % of random-action data lie within 0.3 rad, it splits
# each swing through the bottom in two, and LSCDE fitted to 20 random episodes scored
# -2.16 nats a held-out transition instead of -1.24 (-2.58 against -0.77 near the bottom).
- {joint: theta, quantity: position, units: rad, wrap: minus_pi_to_pi}
- {joint: theta, quantity: velocity, units: rad}
actions:
  kind: box
  low: [-2.5]
  high: [2.5]
initial_state:
- joint: theta
  position: [0.0, 6.283185307179586]
  velocity: [-1.0, 1.0]
# cos(theta - pi): +1 upright, -1 hanging down.
reward:
  name: cos_angle
  params: {observation_index: 0, offset: 3.141592653589793}
limits:
  state_bounds:
  - {joint: theta, quantity: velocity, bounds: [-100.0, 100.0]}
