<?xml version="1.0" encoding="utf-8"?>
<!--
  Sagittarius 6-DOF arm (the seed arm of this project), written by hand as a URDF.

  Source of every kinematic and inertial number: ../shared/seed/EXPERIMENT.md (beside the repository)
  (modified / Craig DH table plus masses, CoMs and principal inertias, taken from
  the seed authors' simulation scripts). sagittarius.toml holds the same arm as a
  DH table.

  Frames: link i's frame is Craig DH frame i, so joint i's origin is the constant
  part of the DH transform,
      Rx(alpha_{i-1}) Dx(a_{i-1}) Rz(theta_i) Dz(d_i)
        -> xyz = (a_{i-1}, -sin(alpha_{i-1}) d_i, cos(alpha_{i-1}) d_i)
           rpy such that Rz(yaw) Ry(pitch) Rx(roll) = Rx(alpha_{i-1}) Rz(theta_i)
  and every joint turns about its local z ("0 0 1"), which is the DH Rz(q_i).
    joint1: alpha 0,     a 0,     d 0.1,  theta 0       -> xyz (0, 0, 0.1)   rpy (0, 0, 0)
    joint2: alpha pi/2,  a 0,     d 0,    theta 0       -> xyz 0             rpy (pi/2, 0, 0)
    joint3: alpha pi,    a 0.36,  d 0,    theta 0.2191  -> xyz (0.36, 0, 0)  rpy (pi, 0, -0.2191)
    joint4: alpha 0,     a -0.23, d 0,    theta -0.2191 -> xyz (-0.23, 0, 0) rpy (0, 0, -0.2191)
    joint5: alpha pi/2,  a -0.08, d 0,    theta pi/2    -> xyz (-0.08, 0, 0) rpy (0, -pi/2, pi/2)
    joint6: alpha -pi/2, a 0,     d 0.05, theta 0       -> xyz (0, 0.05, 0)  rpy (-pi/2, 0, 0)
  (Joint 5 sits at pitch -pi/2, where roll and yaw are not unique; only
  yaw + roll = pi/2 matters, and roll = 0 was chosen.)
  Irrational values are written with 17 significant digits. Entries that are
  exactly zero (e.g. cos(-pi/2) * 0.05) are written as 0.

  Checked with numpy: for all six joints, the 4x4 transform built from xyz/rpy
  matches Rx(alpha) Dx(a) Rz(theta) Dz(d) to within 6.2e-17 (required: 1e-15).
  At 200 random q, M(q) and G(q) computed from this file and from
  sagittarius.toml agree to within 1e-15, and G matches the seed's closed-form
  gravity vector in EXPERIMENT.md to within 6e-15.

  Inertials: origin xyz = CoM in the link frame, rpy 0, principal moments about
  the CoM as ixx/iyy/izz, zero products (as published by the seed). The seed's
  0.8 kg end-effector mass is left out on purpose.

  Gravity is not part of URDF. To match the seed and sagittarius.toml, use
  9.8 m/s^2 along -z of base_link.

  Joint limits are ASSUMED, not published for this model (same values as
  sagittarius.toml, whose header explains them): velocity 3.14 rad/s as in
  NXROBO's sgr532.urdf, position +-pi, effort 10/20/10/5/3/2 N m (joint 2
  carries up to 14.13 N m of static gravity torque in this model).
-->
<robot name="sagittarius">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="3.14" lower="-3.1415926535897931" upper="3.1415926535897931"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.67"/>
      <inertia ixx="0.00128328" ixy="0" ixz="0" iyy="0.00083936" iyz="0" izz="0.00071931"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="3.14" lower="-3.1415926535897931" upper="3.1415926535897931"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <mass value="1.19"/>
      <inertia ixx="0.00102138" ixy="0" ixz="0" iyy="0.02466114" iyz="0" izz="0.02429457"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.36 0 0" rpy="3.1415926535897931 0 -0.2191"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="3.14" lower="-3.1415926535897931" upper="3.1415926535897931"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="-0.115 0 0" rpy="0 0 0"/>
      <mass value="0.84"/>
      <inertia ixx="0.00108061" ixy="0" ixz="0" iyy="0.00886621" iyz="0" izz="0.00954238"/>
    </inertial>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="-0.23 0 0" rpy="0 0 -0.2191"/>
    <axis xyz="0 0 1"/>
    <limit effort="5" velocity="3.14" lower="-3.1415926535897931" upper="3.1415926535897931"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="-0.04 0 0" rpy="0 0 0"/>
      <mass value="0.56"/>
      <inertia ixx="0.00031576" ixy="0" ixz="0" iyy="0.00092996" iyz="0" izz="0.00097912"/>
    </inertial>
  </link>

  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="-0.08 0 0" rpy="0 -1.5707963267948966 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit effort="3" velocity="3.14" lower="-3.1415926535897931" upper="3.1415926535897931"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 0.025 0" rpy="0 0 0"/>
      <mass value="0.39"/>
      <inertia ixx="0.00055896" ixy="0" ixz="0" iyy="0.00053860" iyz="0" izz="0.00017605"/>
    </inertial>
  </link>

  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0.05 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="2" velocity="3.14" lower="-3.1415926535897931" upper="3.1415926535897931"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="0.29"/>
      <inertia ixx="0.00014750" ixy="0" ixz="0" iyy="0.00014680" iyz="0" izz="0.00018328"/>
    </inertial>
  </link>
</robot>
