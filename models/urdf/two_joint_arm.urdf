<?xml version="1.0"?>
<!--
  Two-joint planar arm of Sugiyama (2015) section 3.3.1 (figure 3.5(a) is missing; the
  dimensions are a choice). The arm moves in the x-z plane of the world (the plane
  Meshcat's 2-D view shows); both joints turn about -y, so a positive angle turns +x towards
  +z. Gravity plays no part: the task is kinematic. The shoulder sits at the origin of the base; angle 0 of the shoulder
  points the upper arm along +x; the elbow angle is relative to the upper arm.

  Upper arm: 0.50 m from shoulder axis to elbow axis; forearm: 0.40 m from the elbow axis to
  the centre of the hand, a sphere of radius 0.04 m. Both links are 0.04 m wide boxes
  (collision and visual), shortened by 0.03 m at each joint so that the two links never
  touch each other at the elbow. The arm is kinematic in the book (stepper motors moving
  exactly 5 degrees), so masses only make the model valid: each link an aluminium box
  (2700 kg/m^3) of 0.04 x 0.04 m section, hand 0.72 kg.
-->
<robot name="two_joint_arm">
  <link name="base">
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.06"/></geometry>
      <material name="base_grey"><color rgba="0.3 0.3 0.3 1"/></material>
    </visual>
  </link>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.25 0 0"/>
      <mass value="1.90"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0359" iyz="0" izz="0.0359"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0"/>
      <geometry><box size="0.44 0.04 0.04"/></geometry>
      <material name="arm_blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.25 0 0"/>
      <geometry><box size="0.44 0.04 0.04"/></geometry>
    </collision>
  </link>
  <link name="forearm">
    <inertial>
      <origin xyz="0.2 0 0"/>
      <mass value="1.47"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0198" iyz="0" izz="0.0198"/>
    </inertial>
    <visual>
      <origin xyz="0.18 0 0"/>
      <geometry><box size="0.30 0.04 0.04"/></geometry>
      <material name="arm_blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.18 0 0"/>
      <geometry><box size="0.30 0.04 0.04"/></geometry>
    </collision>
  </link>
  <link name="hand">
    <inertial>
      <mass value="0.72"/>
      <inertia ixx="0.00046" ixy="0" ixz="0" iyy="0.00046" iyz="0" izz="0.00046"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="hand_orange"><color rgba="0.95 0.55 0.1 1"/></material>
    </visual>
    <collision>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="upper_arm"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="10"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.5 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="10"/>
  </joint>
  <joint name="hand_mount" type="fixed">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.4 0 0"/>
  </joint>
</robot>
