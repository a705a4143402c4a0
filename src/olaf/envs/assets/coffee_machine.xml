<!-- Coffee machine: a base, a pod holder (a cup of inner radius 2.5 cm, 4.5 cm deep, rim at
     11 cm) and a lid on a hinge at the holder's back edge (axis +y; 0 = closed, up to 103 degrees
     open). Authored for olaf; the holder's wall segments are listed in full. -->
<mujoco model="coffee_machine">
  <worldbody>
    <body>
      <body name="object">
        <geom name="base" type="box" size="0.06 0.06 0.03" pos="0 0 0.03" condim="3" rgba="0.15 0.15 0.17 1" group="0"/>
        <geom name="column" type="box" size="0.025 0.06 0.06" pos="0.085 0 0.06" condim="3" rgba="0.15 0.15 0.17 1" group="0"/>
        <geom name="holder_floor" type="cylinder" size="0.03 0.0025" pos="0 0 0.0625" condim="4" rgba="0.75 0.75 0.78 1" group="0"/>
        <geom name="wall0" type="box" size="0.0025 0.0118 0.0225" pos="0.02750 0.00000 0.0875" quat="1.00000 0 0 0.00000" condim="4" rgba="0.75 0.75 0.78 1" group="0"/>
        <geom name="wall1" type="box" size="0.0025 0.0118 0.0225" pos="0.01945 0.01945 0.0875" quat="0.92388 0 0 0.38268" condim="4" rgba="0.75 0.75 0.78 1" group="0"/>
        <geom name="wall2" type="box" size="0.0025 0.0118 0.0225" pos="0.00000 0.02750 0.0875" quat="0.70711 0 0 0.70711" condim="4" rgba="0.75 0.75 0.78 1" group="0"/>
        <geom name="wall3" type="box" size="0.0025 0.0118 0.0225" pos="-0.01945 0.01945 0.0875" quat="0.38268 0 0 0.92388" condim="4" rgba="0.75 0.75 0.78 1" group="0"/>
        <geom name="wall4" type="box" size="0.0025 0.0118 0.0225" pos="-0.02750 0.00000 0.0875" quat="0.00000 0 0 1.00000" condim="4" rgba="0.75 0.75 0.78 1" group="0"/>
        <geom name="wall5" type="box" size="0.0025 0.0118 0.0225" pos="-0.01945 -0.01945 0.0875" quat="-0.38268 0 0 0.92388" condim="4" rgba="0.75 0.75 0.78 1" group="0"/>
        <geom name="wall6" type="box" size="0.0025 0.0118 0.0225" pos="-0.00000 -0.02750 0.0875" quat="-0.70711 0 0 0.70711" condim="4" rgba="0.75 0.75 0.78 1" group="0"/>
        <geom name="wall7" type="box" size="0.0025 0.0118 0.0225" pos="0.01945 -0.01945 0.0875" quat="-0.92388 0 0 0.38268" condim="4" rgba="0.75 0.75 0.78 1" group="0"/>
        <site name="holder_center" pos="0 0 0.065" size="0.004" rgba="0 1 0 0.5" group="1"/>
        <body name="lid" pos="0.034 0 0.112">
          <joint name="hinge" type="hinge" axis="0 1 0" range="0 1.8" damping="0.002" frictionloss="0.0005" limited="true"/>
          <geom name="lid" type="box" size="0.034 0.034 0.003" pos="-0.034 0 0.003" density="300" condim="4" rgba="0.2 0.2 0.22 1" group="0"/>
          <geom name="lid_knob" type="box" size="0.004 0.015 0.005" pos="-0.064 0 0.009" density="300" condim="4" rgba="0.8 0.3 0.2 1" group="0"/>
          <site name="lid_tip" pos="-0.068 0 0.003" size="0.004" rgba="1 0 0 0.5" group="1"/>
        </body>
      </body>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 0" name="bottom_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 0.12" name="top_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0.11 0.06 0" name="horizontal_radius_site"/>
    </body>
  </worldbody>
</mujoco>
