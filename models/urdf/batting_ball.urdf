<?xml version="1.0"?>
<!--
  The ball of the ball-batting task (Sugiyama 2015, section 5.3): a free solid sphere of
  radius 0.04 m and 0.15 kg (about a baseball), inertia 2/5 m r^2 = 9.6e-5 kg m^2. Its start
  pose (resting on the pin) is set by the scenario's model directive.
-->
<robot name="batting_ball">
  <link name="ball">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="9.6e-5" ixy="0" ixz="0" iyy="9.6e-5" iyz="0" izz="9.6e-5"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="ball_white"><color rgba="0.95 0.95 0.9 1"/></material>
    </visual>
    <collision>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
</robot>
