<?xml version="1.0"?>
<!-- The 2-DOF arm with right angles rounded as real files write them (1.5708, 1.57079) and a CAD-noise axis. -->
<robot name="two">
  <link name="base"/>
  <link name="l1">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <link name="l2">
    <inertial>
      <origin xyz="0.1 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="2"/>
  </joint>
  <joint name="j2" type="revolute">
    <origin xyz="0 0 0.2" rpy="1.5708 0.4 -1.57079"/>
    <parent link="l1"/>
    <child link="l2"/>
    <axis xyz="1e-7 1 0"/>
    <limit lower="-2" upper="2" effort="5" velocity="2"/>
  </joint>
</robot>
