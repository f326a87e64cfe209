<?xml version="1.0"?>
<!--
  The ball of the ball-balancing task (Sugiyama 2015, section 8.3; the book gives no size):
  a solid rubber ball of radius 0.02 m and mass 0.03 kg (inertia 2/5 m r^2 about any axis),
  friction coefficient 0.6 against the tray, so that it rolls without slipping on tilts up
  to about 60 degrees. A floating body: it rolls, and it can roll off the tray and fall.
-->
<robot name="tray_ball" xmlns:drake="http://drake.mit.edu">
  <link name="ball">
    <inertial><mass value="0.03"/>
      <inertia ixx="4.8e-6" ixy="0" ixz="0" iyy="4.8e-6" iyz="0" izz="4.8e-6"/></inertial>
    <visual><geometry><sphere radius="0.02"/></geometry>
      <material name="ball_orange"><color rgba="0.95 0.45 0.1 1"/></material></visual>
    <collision name="ball_surface"><geometry><sphere radius="0.02"/></geometry>
      <drake:proximity_properties>
        <drake:mu_dynamic value="0.6"/>
        <drake:mu_static value="0.6"/>
      </drake:proximity_properties>
    </collision>
  </link>
</robot>
