<!-- Table scene: floor, a table in front of the robot (robot base origin at the world origin,
     facing +x) and three free objects on it. Table top 1.0 x 1.2 m at z = 0.70 m,
     spanning x = 0.70 .. 1.30 m from the base origin (the arm base is at x = 0.20 m, so
     the near half of the top is in reach). Environment geoms use contype 7 / conaffinity 7:
     they collide with the floor (1/1), the mobile base (2/2) and the arm/hand (4/1). -->
<mujoco model="table">
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-25"/>
  </visual>
  <default>
    <default class="env">
      <geom contype="7" conaffinity="7" friction="1 0.005 0.0001"/>
    </default>
  </default>
  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <material name="wood" rgba="0.55 0.40 0.25 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>
    <body name="table" pos="1.0 0 0">
      <geom name="table_top" class="env" type="box" size="0.3 0.6 0.02" pos="0 0 0.68"
            material="wood"/>
      <geom name="table_leg1" class="env" type="box" size="0.025 0.025 0.33"
            pos="0.26 0.56 0.33" material="wood"/>
      <geom name="table_leg2" class="env" type="box" size="0.025 0.025 0.33"
            pos="0.26 -0.56 0.33" material="wood"/>
      <geom name="table_leg3" class="env" type="box" size="0.025 0.025 0.33"
            pos="-0.26 0.56 0.33" material="wood"/>
      <geom name="table_leg4" class="env" type="box" size="0.025 0.025 0.33"
            pos="-0.26 -0.56 0.33" material="wood"/>
    </body>
    <body name="box_red" pos="0.80 0.15 0.725">
      <freejoint name="box_red"/>
      <geom name="box_red" class="env" type="box" size="0.025 0.025 0.025" mass="0.2"
            rgba="0.8 0.1 0.1 1"/>
    </body>
    <body name="box_blue" pos="0.85 -0.15 0.74">
      <freejoint name="box_blue"/>
      <geom name="box_blue" class="env" type="box" size="0.03 0.05 0.04" mass="0.4"
            rgba="0.1 0.2 0.8 1"/>
    </body>
    <body name="can" pos="0.90 0.0 0.76">
      <freejoint name="can"/>
      <geom name="can" class="env" type="cylinder" size="0.033 0.06" mass="0.35"
            rgba="0.9 0.8 0.1 1"/>
    </body>
  </worldbody>
</mujoco>
