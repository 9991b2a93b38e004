<?xml version="1.0"?>
<!-- The 2-DOF arm on a root link and a link welded to it whose inertias are impossible but never enter the dynamics. -->
<robot name="two">
  <link name="base">
    <!-- principal moments (3e-6, -2.2e-22, 0), as hyq_description's root link -->
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="3e-6" ixy="0" ixz="0" iyy="-2.2e-22" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="mount">
    <inertial>
      <mass value="0"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
    </inertial>
  </link>
  <joint name="weld" type="fixed">
    <parent link="base"/>
    <child link="mount"/>
  </joint>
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
    <parent link="mount"/>
    <child link="l1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="2"/>
  </joint>
  <joint name="j2" type="revolute">
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <parent link="l1"/>
    <child link="l2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="5" velocity="2"/>
  </joint>
</robot>
