<?xml version="1.0"?>
<!--
  The ball-batting robot of Sugiyama (2015) section 5.3 (Fig. 5.6): a two-link planar arm
  hanging from a fixed shoulder, swinging a bat at a ball that rests on a pin in front of it.
  The ball is a separate model (batting_ball.urdf), free in space.

  The book gives the joint ranges (phi1 in [0, pi/4], phi2 in [-pi/4, pi/4]) and the torques;
  the dimensions and masses are a choice, documented here and in
  statrl_drake/drake/ball_batting.py:

  - shoulder axis at (0, 0, 1.0) m, both joints turn about +y, the arm moves in the x-z plane;
    angle 0 is hanging straight down, positive angles swing the arm backwards (towards -x),
    phi2 is relative to link 1;
  - link1: 0.40 m shoulder to elbow, a solid cylinder of radius 0.03 m, 6.0 kg (centre of mass
    at mid-length, inertia m (3 r^2 + L^2) / 12 = 0.08135 transverse, m r^2 / 2 = 0.0027 axial);
  - link2, the bat: a box 0.06 (x) x 0.08 (y) x 0.40 (z) m from the elbow down, 3.0 kg
    (inertia m (b^2 + c^2) / 12: ixx 0.0416, iyy 0.0409, izz 0.0025);
  - joint damping 0.5 N m s/rad at both joints; joint stops at the book's ranges;
  - the pin: a vertical rod of radius 0.012 m from the ground to 0.26 m, at x = 0.10 m, welded
    to the world; the ball (radius 0.04 m) rests on its top with its centre at (0.10, 0, 0.30);
  - a ground slab (visual only) at z = 0, the level the ball's carry is measured on.

  Collisions: the ball collides with the pin and with both links; the arm does not collide
  with the pin or the ground (a collision filter group): the pin only holds the ball.
-->
<robot name="ball_batting" xmlns:drake="http://drake.mit.edu">
  <link name="base">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
      <material name="base_grey"><color rgba="0.4 0.4 0.4 1"/></material>
    </visual>
    <visual>
      <origin xyz="-0.3 0 -0.5"/>
      <geometry><box size="0.06 0.06 1.0"/></geometry>
      <material name="base_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.15 0 0"/>
      <geometry><box size="0.3 0.04 0.04"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="6.0"/>
      <inertia ixx="0.08135" ixy="0" ixz="0" iyy="0.08135" iyz="0" izz="0.0027"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2"/>
      <geometry><cylinder radius="0.03" length="0.4"/></geometry>
      <material name="link_blue"><color rgba="0.2 0.35 0.7 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.2"/>
      <geometry><cylinder radius="0.03" length="0.4"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="3.0"/>
      <inertia ixx="0.0416" ixy="0" ixz="0" iyy="0.0409" iyz="0" izz="0.0025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2"/>
      <geometry><box size="0.06 0.08 0.4"/></geometry>
      <material name="bat_brown"><color rgba="0.6 0.4 0.2 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="joint_grey"><color rgba="0.6 0.6 0.6 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.2"/>
      <geometry><box size="0.06 0.08 0.4"/></geometry>
    </collision>
  </link>
  <link name="pin">
    <visual>
      <origin xyz="0 0 0.13"/>
      <geometry><cylinder radius="0.012" length="0.26"/></geometry>
      <material name="pin_grey"><color rgba="0.7 0.7 0.7 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.13"/>
      <geometry><cylinder radius="0.012" length="0.26"/></geometry>
    </collision>
  </link>
  <link name="ground">
    <visual>
      <origin xyz="1.5 0 -0.01"/>
      <geometry><box size="4.0 1.0 0.02"/></geometry>
      <material name="ground_green"><color rgba="0.55 0.7 0.5 1"/></material>
    </visual>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 1.0"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.7853981633974483" effort="1000" velocity="1000"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="1000" velocity="1000"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="pin_weld" type="fixed">
    <parent link="world"/>
    <child link="pin"/>
    <origin xyz="0.1 0 0"/>
  </joint>
  <joint name="ground_weld" type="fixed">
    <parent link="world"/>
    <child link="ground"/>
    <origin xyz="0 0 0"/>
  </joint>
  <drake:collision_filter_group name="arm_and_pin">
    <drake:member link="base"/>
    <drake:member link="link1"/>
    <drake:member link="link2"/>
    <drake:member link="pin"/>
    <drake:ignored_collision_filter_group name="arm_and_pin"/>
  </drake:collision_filter_group>
</robot>
