<!-- Inertia from geometry (inertiafromgeom="auto": bodies without <inertial>): sphere,
     capsule, cylinder, ellipsoid and box, by density (default 1000) or mass, placed by pos and
     quat or by fromto, inside a <frame>, a geom of group 4 outside inertiagrouprange, and a
     mesh geom with mass 0 (visual only, never read). -->
<mujoco model="geom_inertia">
  <compiler angle="radian" inertiagrouprange="0 3"/>
  <asset>
    <mesh name="never_read" vertex="0 0 0 1 0 0 0 1 0 0 0 1"/>
  </asset>
  <worldbody>
    <body name="b1" pos="0 0 0.1">
      <joint name="j1" axis="0 0 1"/>
      <geom type="sphere" size="0.05" pos="0.05 0 0"/>
      <geom type="capsule" fromto="0 0 0 0.3 0.05 0.02" size="0.03"/>
      <geom type="mesh" mesh="never_read" mass="0"/>
      <body name="b2" pos="0.3 0 0">
        <joint name="j2" axis="0 1 0"/>
        <geom type="cylinder" size="0.025 0.12" pos="0.12 0 0" quat="1 0 1 0" mass="0.7"/>
        <geom type="box" size="0.04 0.03 0.02" pos="0.25 0 0.01" euler="0.1 0.2 0.3" density="2700"/>
        <geom type="box" size="0.5 0.5 0.5" group="4"/>
        <frame pos="0.1 0 0.05" quat="0.9 0 0.2 0.1">
          <geom type="ellipsoid" size="0.03 0.02 0.01" pos="0.02 0 0" density="800"/>
        </frame>
        <body name="b3" pos="0.3 0 0">
          <joint name="j3" axis="1 0 0"/>
          <geom type="capsule" size="0.02 0.05" pos="0.05 0.01 0" zaxis="1 0.2 0"/>
          <geom type="cylinder" fromto="0.1 0 0 0.1 0.08 0" size="0.015" mass="0.2"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
