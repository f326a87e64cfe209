<?xml version="1.0"?>
<!--
  Workspace of the two-joint arm (Sugiyama 2015, section 3.3.1): one obstacle and the object
  to touch, both fixed (welded to the world by the scenario). Positions are in the arm's
  frame (shoulder at the origin, the arm in the x-z plane).

  Obstacle: a box 0.25 m (x) by 0.34 m (z), centred at (x, z) = (0, 0.73): it covers radii
  about 0.56-0.9 m straight ahead of the shoulder at 90 degrees, so the extended arm cannot sweep
  across it and must fold its elbow to pass under it (or go round below the shoulder).
  Object: a sphere of radius 0.035 m at (x, z) = (-0.65, 0.375), 0.75 m from the shoulder at
  150 degrees, on the far side of the obstacle from the arm's start.
-->
<robot name="arm_workspace">
  <link name="obstacle">
    <visual>
      <origin xyz="0 0 0.73"/>
      <geometry><box size="0.25 0.10 0.34"/></geometry>
      <material name="obstacle_black"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.73"/>
      <geometry><box size="0.25 0.10 0.34"/></geometry>
    </collision>
  </link>
  <link name="object">
    <visual>
      <origin xyz="-0.65 0 0.375"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="object_green"><color rgba="0.1 0.75 0.25 1"/></material>
    </visual>
    <collision>
      <origin xyz="-0.65 0 0.375"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="object_fixed" type="fixed">
    <parent link="obstacle"/>
    <child link="object"/>
  </joint>
</robot>
