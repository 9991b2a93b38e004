<!-- MJCF's default angle unit is degrees: euler, axisangle, hinge range and ref below are in
     degrees (no <compiler angle>). radians.xml is the same arm in radians. -->
<mujoco model="degrees">
  <compiler eulerseq="zyx"/>
  <worldbody>
    <body name="base" pos="0 0 0.1">
      <inertial pos="0 0 0" mass="2" diaginertia="0.01 0.01 0.01"/>
      <body name="upper" pos="0 0 0.2" euler="30 0 90">
        <joint name="shoulder" axis="0 1 0" range="-90 120" ref="15"/>
        <inertial pos="0.1 0.01 0" mass="1.5" diaginertia="0.004 0.02 0.021"/>
        <body name="fore" pos="0.3 0 0" axisangle="1 1 0 45">
          <joint name="elbow" axis="0 0 1" range="-150 150"/>
          <inertial pos="0.12 0 0.02" euler="10 20 30" mass="0.8" diaginertia="0.001 0.009 0.0095"/>
          <body name="hand" pos="0.25 0 0">
            <joint name="wrist" axis="1 0 0" ref="-30"/>
            <inertial pos="0.03 0.01 0" mass="0.3" diaginertia="0.0004 0.0003 0.0002"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
