# The ball-batting robot, Sugiyama (2015) section 5.3 (active policy iteration, Fig. 5.7).
# Dimensions and masses are not in the book: see models/urdf/ball_batting.urdf and
# statrl_drake.drake.ball_batting.BallBatting.
name: ball_batting
description: >-
  A two-link arm (shoulder phi1 in [0, pi/4], elbow phi2 in [-pi/4, pi/4]) swings a bat at a
  ball resting on a pin; two torque actions (50, -35) and (-50, 10) N m with Gaussian noise of
  variance 3 per joint. Reward: the carry of the ball, once, at the first arm-ball contact.
source: Sugiyama (2015), Statistical Reinforcement Learning, section 5.3
plant:
  kind: multibody
  directives:
  - add_model:
      name: arm
      file: package://statrl_drake_models/ball_batting.urdf
  - add_model:
      name: ball
      file: package://statrl_drake_models/batting_ball.urdf
      # Resting on the pin's top (0.26 m) at x = 0.10 m: centre at 0.26 + 0.04.
      default_free_body_pose:
        ball:
          base_frame: world
          translation: [0.1, 0.0, 0.3]
  # The book's 7.5 ms simulation step; contact (arm-ball, ball-pin) and the joint stops are
  # Drake's discrete contact model (SAP, lagged approximation).
  time_step: 0.0075
  use_sampled_output_ports: false
  gravity: [0.0, 0.0, -9.81]
# The next state is observed after 10 simulation steps.
control_period: 0.075
horizon: 10
actuators:
- joint: shoulder
- joint: elbow
# The book's state order (phi1, phi1dot, phi2, phi2dot).
observation:
# Bounds: the joint stops, widened by 0.01 rad (the discrete solver's stops give way by ~1e-5).
- {joint: shoulder, quantity: position, units: rad, bounds: [-0.01, 0.7953981633974483]}
- {joint: shoulder, quantity: velocity, units: rad}
- {joint: elbow, quantity: position, units: rad, bounds: [-0.7953981633974483, 0.7953981633974483]}
- {joint: elbow, quantity: velocity, units: rad}
actions:
  kind: discrete
  values: [[50.0, -35.0], [-50.0, 10.0]]
  # Variance 3 (N m)^2 per joint, drawn per decision and held for its 10 steps.
  noise_std: [1.7320508075688772, 1.7320508075688772]
# The book's start state (pi/4, 0, 0, 0); the ball at rest on the pin (the directive above).
initial_state:
- {joint: shoulder, position: [0.7853981633974483, 0.7853981633974483]}
- {joint: elbow, position: [0.0, 0.0]}
reward:
  name: ball_carry
  params: {ground_height: 0.0, rest_tolerance: 0.002, rest_speed: 0.05}
