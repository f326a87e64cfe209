# Two-joint planar arm among obstacles, Sugiyama (2015) section 3.3.1 (GGK vs OGK, figs.
# 3.5-3.9). A kinematic grid task: see statrl_drake.drake.arm.TwoJointArm and the URDFs.
name: two_joint_arm
description: >-
  A planar two-joint arm moves its shoulder or its elbow by 5 degrees per step; a move
  whose swept arm would hit the obstacle is refused; reward +1 when the hand touches the
  object (section 3.3.1).
source: Sugiyama (2015), Statistical Reinforcement Learning, section 3.3.1
task: two_joint_arm
plant:
  kind: multibody
  directives:
  - add_model:
      name: arm
      file: package://statrl_drake_models/two_joint_arm.urdf
  - add_weld:
      parent: world
      child: arm::base
  - add_model:
      name: workspace
      file: package://statrl_drake_models/arm_workspace.urdf
  - add_weld:
      parent: world
      child: workspace::obstacle
gamma: 0.9
grid:
  model_instance: arm
  # Joint-angle grid in degrees: [first, last]; the 5-degree step of the book.
  joints:
  - {joint: shoulder, range_deg: [0.0, 180.0]}
  - {joint: elbow, range_deg: [-160.0, 160.0]}
  step_deg: 5.0
  # Swept-motion check: the collision checker tests configurations this far apart along a
  # move.
  edge_step_deg: 1.0
  # The hand touches the object when their signed distance is at most this (m); the object
  # is excluded from the motion's collision checks (the hand may press into it).
  touch:
    robot_body: hand
    object_body: object
    distance: 0.0
  # Start "A" of figs. 3.6-3.9 (degrees), in the bottom-left of the state space: the arm
  # stretched to the right of the obstacle.
  start_deg: [10.0, -20.0]
