<?xml version="1.0"?>
<!--
  A Khepera-like two-wheeled differential-drive robot (Sugiyama 2015, section 3.3.2).

  Dimensions follow the Khepera I: a cylindrical body of diameter 55 mm (radius 0.0275 m) and
  height 30 mm, mass 0.07 kg, two wheels of diameter 15 mm on an axle 53 mm long (the wheel
  base). The body floats 3 mm above the floor (the wheels and a caster carry it), so its
  collision cylinder spans z = 0.003 .. 0.033 m; obstacles are vertical prisms taller than
  that, so contact is a planar question.

  Eight infrared sensors sit on the rim at z = 0.018 m, each looking radially outwards
  (angles from the robot's forward x axis, positive to the left):
    s1 +90 (left), s2 +45, s3 +10, s4 -10 (front), s5 -45, s6 -90 (right),
    s7 -165, s8 +165 (back).
  They are drawn as small visual boxes only: the ray queries are made by
  statrl_drake.drake.khepera from these poses (listed again in systems/khepera_*.yaml).

  The robot moves in the floor plane: statrl_drake.drake.khepera adds a PlanarJoint (x, y,
  yaw) from the world to base_link.
-->
<robot name="khepera">
  <material name="khepera_body"><color rgba="0.2 0.45 0.85 1"/></material>
  <material name="khepera_dark"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="khepera_sensor"><color rgba="0.9 0.2 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.018"/>
      <mass value="0.07"/>
      <!-- solid cylinder r = 0.0275 m, h = 0.03 m -->
      <inertia ixx="1.848e-5" iyy="1.848e-5" izz="2.647e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.018"/>
      <geometry><cylinder radius="0.0275" length="0.03"/></geometry>
      <material name="khepera_body"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.018"/>
      <geometry><cylinder radius="0.0275" length="0.03"/></geometry>
    </collision>
    <!-- heading marker on top, towards the front -->
    <visual>
      <origin xyz="0.014 0 0.0335"/>
      <geometry><box size="0.018 0.006 0.002"/></geometry>
      <material name="khepera_dark"/>
    </visual>
    <!-- wheels (visual only), axle along y, 0.0265 m either side of the centre -->
    <visual>
      <origin xyz="0 0.0265 0.0075" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.0075" length="0.003"/></geometry>
      <material name="khepera_dark"/>
    </visual>
    <visual>
      <origin xyz="0 -0.0265 0.0075" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.0075" length="0.003"/></geometry>
      <material name="khepera_dark"/>
    </visual>
    <!-- the eight IR sensors, at radius 0.0275 m, z = 0.018 m -->
    <visual><origin xyz="0.0000 0.0275 0.018" rpy="0 0 1.5708"/>
      <geometry><box size="0.003 0.006 0.004"/></geometry><material name="khepera_sensor"/></visual>
    <visual><origin xyz="0.0194 0.0194 0.018" rpy="0 0 0.7854"/>
      <geometry><box size="0.003 0.006 0.004"/></geometry><material name="khepera_sensor"/></visual>
    <visual><origin xyz="0.0271 0.0048 0.018" rpy="0 0 0.1745"/>
      <geometry><box size="0.003 0.006 0.004"/></geometry><material name="khepera_sensor"/></visual>
    <visual><origin xyz="0.0271 -0.0048 0.018" rpy="0 0 -0.1745"/>
      <geometry><box size="0.003 0.006 0.004"/></geometry><material name="khepera_sensor"/></visual>
    <visual><origin xyz="0.0194 -0.0194 0.018" rpy="0 0 -0.7854"/>
      <geometry><box size="0.003 0.006 0.004"/></geometry><material name="khepera_sensor"/></visual>
    <visual><origin xyz="0.0000 -0.0275 0.018" rpy="0 0 -1.5708"/>
      <geometry><box size="0.003 0.006 0.004"/></geometry><material name="khepera_sensor"/></visual>
    <visual><origin xyz="-0.0266 -0.0071 0.018" rpy="0 0 -2.8798"/>
      <geometry><box size="0.003 0.006 0.004"/></geometry><material name="khepera_sensor"/></visual>
    <visual><origin xyz="-0.0266 0.0071 0.018" rpy="0 0 2.8798"/>
      <geometry><box size="0.003 0.006 0.004"/></geometry><material name="khepera_sensor"/></visual>
  </link>
</robot>
