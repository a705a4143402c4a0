<!-- Threading's needle: a graspable handle (+x is the pointing direction) and a thin shaft whose
     end is the tip. Authored for olaf; sizes in metres. -->
<mujoco model="needle">
  <worldbody>
    <body>
      <body name="object">
        <geom name="handle" type="box" size="0.04 0.011 0.011" pos="0 0 0" density="400"
              friction="1.5 0.3 0.1" solimp="0.998 0.998 0.001" solref="0.001 1" condim="4"
              rgba="0.15 0.35 0.8 1" group="0"/>
        <geom name="collar" type="box" size="0.006 0.006 0.006" pos="0.046 0 0" density="400"
              condim="4" rgba="0.6 0.6 0.65 1" group="0"/>
        <geom name="shaft" type="box" size="0.045 0.003 0.003" pos="0.097 0 0" density="400"
              condim="4" rgba="0.85 0.85 0.9 1" group="0"/>
        <site name="tip" pos="0.142 0 0" size="0.004" rgba="1 0.2 0.2 1" group="1"/>
        <site name="grip" pos="-0.01 0 0" size="0.004" rgba="0 0 0 0" group="1"/>
      </body>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 -0.011" name="bottom_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 0.011" name="top_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0.142 0.011 0" name="horizontal_radius_site"/>
    </body>
  </worldbody>
</mujoco>
