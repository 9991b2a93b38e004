<!-- Default classes: nesting (arm inherits main, wrist inherits arm), childclass on a body,
     class on an element overriding the childclass, and defaults for geoms. -->
<mujoco model="classes">
  <compiler angle="radian"/>
  <default>
    <joint axis="0 1 0" damping="0.5"/>
    <geom type="box" size="0.05 0.05 0.05" density="500"/>
    <default class="arm">
      <joint armature="0.02" range="-2 2" frictionloss="0.3"/>
      <default class="wrist">
        <joint axis="1 0 0" armature="0.005" damping="0.1"/>
        <geom type="capsule" size="0.02 0.04"/>
      </default>
    </default>
    <default class="slider">
      <joint type="slide" axis="0 0 1" range="-0.1 0.3" armature="1.5" damping="20"/>
    </default>
  </default>
  <worldbody>
    <body name="carriage" childclass="slider">
      <joint name="lift"/>
      <geom size="0.1 0.1 0.05"/>
      <body name="link1" pos="0 0 0.1" childclass="arm">
        <joint name="j1" axis="0 0 1"/>
        <geom pos="0.1 0 0" size="0.1 0.03 0.03"/>
        <body name="link2" pos="0.2 0 0">
          <joint name="j2"/>
          <geom pos="0.1 0 0" size="0.1 0.025 0.025" class="main"/>
          <body name="link3" pos="0.2 0 0">
            <joint name="j3" class="wrist"/>
            <geom class="wrist" pos="0.04 0 0" quat="1 0 1 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
