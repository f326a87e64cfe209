# Swing-up inverted pendulum on a cart, Sugiyama (2015) section 4.5.1.
# Load with statrl_drake.drake.make_env("cartpole") or DrakeEnv.from_yaml("systems/cartpole.yaml").
name: cartpole
description: >-
  A pole hinged on a cart on an unbounded track; push the cart with +50, -50 or 0 N to swing
  the pole up. Observation (phi, phidot) with phi = 0 upright, wrapped to [0, 2 pi).
source: Sugiyama (2015), Statistical Reinforcement Learning, section 4.5.1
plant:
  kind: multibody
  directives:
  - add_model:
      name: cartpole
      file: package://statrl_drake_models/cartpole.urdf
  # Continuous plant with an error-controlled integrator: on this smooth, contact-free model
  # it is both faster and far more accurate than a discrete plant at 1 ms (see bench_drake).
  time_step: 0.0
  gravity: [0.0, 0.0, -9.8]
simulator:
  integration_scheme: runge_kutta3
  accuracy: 1.0e-4
  max_step_size: 0.1
  use_error_control: true
control_period: 0.1
horizon: 100
actuators:
- joint: cart_slider
observation:
- {joint: pole_hinge, quantity: position, units: rad, wrap: zero_to_two_pi}
- {joint: pole_hinge, quantity: velocity, units: rad}
actions:
  kind: discrete
  values: [[50.0], [-50.0], [0.0]]
initial_state:
# Uniform over the book's state ranges; the cart starts at rest at the origin.
- joint: pole_hinge
  position: [0.0, 6.283185307179586]
  velocity: [-3.141592653589793, 3.141592653589793]
- joint: cart_slider
  position: [0.0, 0.0]
  velocity: [0.0, 0.0]
reward:
  name: cos_angle
  params: {observation_index: 0}
limits:
  # Random and constant pushes keep |phidot| under 16 rad/s; a pole spinning 60 times faster
  # is a broken start state or a diverged simulation, and the error-controlled integrator
  # would take tiny steps to follow it.
  state_bounds:
  - {joint: pole_hinge, quantity: velocity, bounds: [-1000.0, 1000.0]}
