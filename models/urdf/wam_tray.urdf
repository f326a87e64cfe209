<?xml version="1.0"?>
<!--
  A 7-DOF arm of about the size of a Barrett WAM, hanging upside down from the ceiling, with a
  circular tray of radius 0.24 m at its end effector: the ball-balancing robot of Sugiyama
  (2015) section 8.3. Not the WAM's own model (its files are not distributed with Drake's
  pip package); the lengths follow the WAM's published kinematics and the masses are
  rounded from it.

  Frames: the base frame hangs from the ceiling (weld it to the world at z = 2.0 m, see
  systems/ball_balancing.yaml); z up, x forward. At q = 0 the upper arm hangs straight down,
  the forearm points forward (+x) horizontally and the tray lies level, its top surface
  0.06 m above the forearm axis.

  joint            axis (parent frame)   from parent         child link    mass [kg]
  base_yaw         z                     (0, 0, -0.15)       shoulder      5.0
  shoulder_pitch   y                     (0, 0, -0.10)       shoulder_2    3.0
  upper_arm_twist  z                     (0, 0, 0)           upper_arm     4.0  (0.55 m long)
  elbow_pitch      y                     (0, 0, -0.55)       forearm       1.5  (0.30 m long)
  wrist_roll       x (forearm axis)      (0.30, 0, 0)        wrist_1       0.4
  wrist_pitch      y                     (0.04, 0, 0)        wrist_2       0.4
  flange_yaw       z (tray normal)       (0.04, 0, 0)        flange        0.2
  (fixed)                                (0, 0, 0.06)        tray          0.8  (radius 0.24 m,
                                                                                  5 mm thick)
  The tray frame's origin is the centre of its top surface, its z axis the surface normal:
  wrist_roll tilts the tray about its x axis (the ball moves along tray y, the "roll" axis),
  elbow_pitch about its y axis (the ball moves along tray x, the "pitch" axis), and also
  lowers or raises it. Only the tray has collision geometry: a ball that leaves it falls
  freely past the arm. Link inertias are those of solid cylinders or boxes of the visual
  shapes. No joint damping or friction: the PD controller is the only damping.
-->
<robot name="wam_tray" xmlns:drake="http://drake.mit.edu">
  <link name="base">
    <inertial><origin xyz="0 0 -0.075"/><mass value="10.0"/>
      <inertia ixx="0.052" ixy="0" ixz="0" iyy="0.052" iyz="0" izz="0.067"/></inertial>
    <visual><origin xyz="0 0 -0.075"/><geometry><box size="0.2 0.2 0.15"/></geometry>
      <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material></visual>
  </link>
  <link name="shoulder">
    <inertial><origin xyz="0 0 -0.05"/><mass value="5.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><origin xyz="0 0 -0.05"/><geometry><cylinder radius="0.08" length="0.1"/></geometry>
      <material name="white"><color rgba="0.9 0.9 0.9 1"/></material></visual>
  </link>
  <link name="shoulder_2">
    <inertial><mass value="3.0"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/></inertial>
    <visual><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.07" length="0.14"/></geometry>
      <material name="white"/></visual>
  </link>
  <link name="upper_arm">
    <inertial><origin xyz="0 0 -0.275"/><mass value="4.0"/>
      <inertia ixx="0.104" ixy="0" ixz="0" iyy="0.104" iyz="0" izz="0.0045"/></inertial>
    <visual><origin xyz="0 0 -0.275"/><geometry><cylinder radius="0.045" length="0.55"/></geometry>
      <material name="white"/></visual>
  </link>
  <link name="forearm">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.5"/>
      <inertia ixx="0.0012" ixy="0" ixz="0" iyy="0.0119" iyz="0" izz="0.0119"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.04" length="0.3"/></geometry>
      <material name="white"/></visual>
    <visual><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="grey"/></visual>
  </link>
  <link name="wrist_1">
    <inertial><origin xyz="0.02 0 0"/><mass value="0.4"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/></inertial>
    <visual><origin xyz="0.02 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.035" length="0.04"/></geometry>
      <material name="grey"/></visual>
  </link>
  <link name="wrist_2">
    <inertial><origin xyz="0.02 0 0"/><mass value="0.4"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/></inertial>
    <visual><origin xyz="0.02 0 0.0"/><geometry><box size="0.04 0.06 0.06"/></geometry>
      <material name="grey"/></visual>
  </link>
  <link name="flange">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 0 0.03"/><geometry><cylinder radius="0.02" length="0.06"/></geometry>
      <material name="grey"/></visual>
  </link>
  <link name="tray">
    <inertial><origin xyz="0 0 -0.0025"/><mass value="0.8"/>
      <inertia ixx="0.01152" ixy="0" ixz="0" iyy="0.01152" iyz="0" izz="0.02304"/></inertial>
    <visual><origin xyz="0 0 -0.0025"/><geometry><cylinder radius="0.24" length="0.005"/></geometry>
      <material name="tray_blue"><color rgba="0.3 0.5 0.8 1"/></material></visual>
    <collision name="tray_surface"><origin xyz="0 0 -0.0025"/>
      <geometry><cylinder radius="0.24" length="0.005"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.6"/>
        <drake:mu_static value="0.6"/>
      </drake:proximity_properties>
    </collision>
  </link>

  <joint name="base_yaw" type="revolute">
    <parent link="base"/><child link="shoulder"/><origin xyz="0 0 -0.15"/><axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="1000" velocity="10"/>
  </joint>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder"/><child link="shoulder_2"/><origin xyz="0 0 -0.10"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="1000" velocity="10"/>
  </joint>
  <joint name="upper_arm_twist" type="revolute">
    <parent link="shoulder_2"/><child link="upper_arm"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="1000" velocity="10"/>
  </joint>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/><origin xyz="0 0 -0.55"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1000" velocity="10"/>
  </joint>
  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/><child link="wrist_1"/><origin xyz="0.30 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="1000" velocity="10"/>
  </joint>
  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist_1"/><child link="wrist_2"/><origin xyz="0.04 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1000" velocity="10"/>
  </joint>
  <joint name="flange_yaw" type="revolute">
    <parent link="wrist_2"/><child link="flange"/><origin xyz="0.04 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="1000" velocity="10"/>
  </joint>
  <joint name="tray_mount" type="fixed">
    <parent link="flange"/><child link="tray"/><origin xyz="0 0 0.06"/>
  </joint>
</robot>
