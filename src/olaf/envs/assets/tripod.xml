<!-- Threading's tripod: three legs, a post and a vertical ring (axis along +x, inner radius
     2 cm) that the needle's tip must pass through. Authored for olaf; generated geometry is
     listed in full so the file is the single source of truth. -->
<mujoco model="tripod">
  <worldbody>
    <body>
      <body name="object">
        <geom name="leg0" type="capsule" size="0.005" fromto="0.0000 0.0500 0.005 0 0 0.085" condim="3" rgba="0.3 0.3 0.3 1" group="0"/>
        <geom name="leg1" type="capsule" size="0.005" fromto="-0.0433 -0.0250 0.005 0 0 0.085" condim="3" rgba="0.3 0.3 0.3 1" group="0"/>
        <geom name="leg2" type="capsule" size="0.005" fromto="0.0433 -0.0250 0.005 0 0 0.085" condim="3" rgba="0.3 0.3 0.3 1" group="0"/>
        <geom name="post" type="cylinder" size="0.006 0.0115" pos="0 0 0.0945" condim="3" rgba="0.3 0.3 0.3 1" group="0"/>
        <geom name="ring0" type="box" size="0.005 0.004 0.01" pos="0 0.02400 0.13000" quat="1.00000 0.00000 0 0" condim="4" rgba="0.85 0.55 0.1 1" group="0"/>
        <geom name="ring1" type="box" size="0.005 0.004 0.01" pos="0 0.01697 0.14697" quat="0.92388 0.38268 0 0" condim="4" rgba="0.85 0.55 0.1 1" group="0"/>
        <geom name="ring2" type="box" size="0.005 0.004 0.01" pos="0 0.00000 0.15400" quat="0.70711 0.70711 0 0" condim="4" rgba="0.85 0.55 0.1 1" group="0"/>
        <geom name="ring3" type="box" size="0.005 0.004 0.01" pos="0 -0.01697 0.14697" quat="0.38268 0.92388 0 0" condim="4" rgba="0.85 0.55 0.1 1" group="0"/>
        <geom name="ring4" type="box" size="0.005 0.004 0.01" pos="0 -0.02400 0.13000" quat="0.00000 1.00000 0 0" condim="4" rgba="0.85 0.55 0.1 1" group="0"/>
        <geom name="ring5" type="box" size="0.005 0.004 0.01" pos="0 -0.01697 0.11303" quat="-0.38268 0.92388 0 0" condim="4" rgba="0.85 0.55 0.1 1" group="0"/>
        <geom name="ring6" type="box" size="0.005 0.004 0.01" pos="0 -0.00000 0.10600" quat="-0.70711 0.70711 0 0" condim="4" rgba="0.85 0.55 0.1 1" group="0"/>
        <geom name="ring7" type="box" size="0.005 0.004 0.01" pos="0 0.01697 0.11303" quat="-0.92388 0.38268 0 0" condim="4" rgba="0.85 0.55 0.1 1" group="0"/>
        <site name="ring_center" pos="0 0 0.13" size="0.004" rgba="0 1 0 0.5" group="1"/>
      </body>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 0" name="bottom_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 0.16" name="top_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0.05 0.05 0" name="horizontal_radius_site"/>
    </body>
  </worldbody>
</mujoco>
