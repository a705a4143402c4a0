<!-- Coffee's pod: a short cylinder. Authored for olaf; sizes in metres. -->
<mujoco model="pod">
  <worldbody>
    <body>
      <body name="object">
        <geom name="pod" type="cylinder" size="0.018 0.02" pos="0 0 0" density="300"
              friction="1.5 0.3 0.1" solimp="0.998 0.998 0.001" solref="0.001 1" condim="4"
              rgba="0.55 0.3 0.15 1" group="0"/>
        <geom name="cap" type="cylinder" size="0.0185 0.002" pos="0 0 0.018" density="300"
              condim="4" rgba="0.85 0.75 0.3 1" group="0"/>
      </body>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 -0.02" name="bottom_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 0.02" name="top_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0.018 0.018 0" name="horizontal_radius_site"/>
    </body>
  </worldbody>
</mujoco>
