<?xml version="1.0"?>
<!-- The valid 2-DOF arm with malformed visual, collision and material elements, which armgen ignores. -->
<robot name="two">
  <link name="base"/>
  <material name="blue"><color rgba="0 0 0.8"/></material>
  <link name="l1">
    <visual>
      <geometry><mesh/></geometry>
      <material name="red"><color rgba="red"/></material>
    </visual>
    <collision>
      <origin xyz="0 0"/>
      <geometry><box size="0.1 0.1"/><cylinder radius="x"/></geometry>
    </collision>
    <visual><geometry/><geometry/></visual>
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
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <parent link="l1"/>
    <child link="l2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="5" velocity="2"/>
  </joint>
  <gazebo reference="l1"><material>Gazebo/Blue</material><mu1 value="oops"/></gazebo>
  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type><joint/></transmission>
</robot>
