<!-- Several joints in one body: they act in sequence, each about its own pos and axis in the
     body frame moved by the joints before it (a universal joint with offset axes, then a
     slide), with ref offsets, and a second body with two joints and no names. -->
<mujoco model="multijoint">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base">
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <body name="arm" pos="0 0 0.3" quat="0.9 0.1 0.3 0.2">
        <joint name="yaw" axis="0 0 1" pos="0.02 0 0" ref="0.3"/>
        <joint name="pitch" axis="0 1 0" pos="0 0.03 -0.01" range="-1.5 1.5"/>
        <joint name="extend" type="slide" axis="1 0 0" pos="0.05 0 0" ref="0.02" range="-0.1 0.2"/>
        <inertial pos="0.2 0.01 -0.02" quat="0.8 0.2 0.1 0.3" mass="2" diaginertia="0.003 0.03 0.031"/>
        <body name="tip" pos="0.4 0 0">
          <joint axis="1 0 0"/>
          <joint axis="0 0 1" pos="0 0 0.05"/>
          <inertial pos="0.05 0 0.01" mass="0.5" diaginertia="0.001 0.0012 0.0013"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
