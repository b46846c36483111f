<!-- Glove-box pouring scene (thesis §4.1.2, Figs. 4.13–4.15): a glove box on a
     stand in front of the robot, two source beakers on a shelf, and a scale with the main
     beaker. The robot's base origin starts at the world origin facing +x; its arm reaches
     into the box through the open front (the box's port on the robot side).

     Glove box (static, class env 7/7): stand x 0.45..1.05, y -0.45..0.45 up to z 0.73; floor
     plate to z = 0.75; back wall at x = 1.05, side walls at y = +-0.45, roof at z = 1.35 (walls
     10 mm, transparent, they collide); the front (x = 0.45) is open. Shelf: x 0.60..0.76,
     y 0.12..0.42, top at z = 0.80.

     Source beakers (free bodies, graspable): `beaker_a` at (0.68, 0.20), `beaker_b` at
     (0.68, 0.33), standing on the shelf. Glass 80 g, outer r 30 mm (60 mm across: the open
     hand's 80 mm takes it), 100 mm tall, 5 mm bottom; inner r 27.5 mm, depth 95 mm (225 ml).
     Body frame = grip point: the axis at mid-height, z = 0.85. Contents at start: 100 g
     (beaker_a, copper chloride solution, 42 mm deep) and 80 g (beaker_b, molybdenum sulfide
     suspension); fill angles 62.65 deg and 66.79 deg.

     Scale (static): base at (0.68, -0.20), 120 x 120 mm, z 0.75..0.77; pan `scale_pan`, 50 g,
     100 x 100 x 8 mm, z 0.77..0.778, on the force sensor `scale_force` (site `scale_site` at
     the base-pan joint, world-aligned): an ATI Nano17 used as a scale in the thesis. Main
     beaker `beaker_scale` (free body, not graspable) on the pan: glass 120 g, outer r 45 mm,
     90 mm tall, 5 mm bottom; inner r 42 mm, depth 85 mm (471 ml); mouth at z = 0.868; empty.

     Each beaker B has a site `B_mouth` (the mouth's centre, z out of the mouth), a child body
     `B_content` at the inner bottom (the content as a mass-carrying body) with a visual geom
     `B_content`, and the numeric `B_pour` (inner radius, inner depth, start content kg; the
     content body's own inertial is overwritten from it). sim.pouring.PourModel
     (`pour_beakers`) moves content between them; density 1000 kg/m3, weir coefficient 0.6. -->
<mujoco model="pouring">
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="200" elevation="-25"/>
  </visual>
  <custom>
    <text name="graspable" data="beaker_a beaker_b"/>
    <text name="pour_beakers" data="beaker_a beaker_b beaker_scale"/>
    <numeric name="pour_density" data="1000"/>
    <numeric name="pour_discharge" data="0.6"/>
    <numeric name="beaker_a_pour" data="0.0275 0.095 0.100"/>
    <numeric name="beaker_b_pour" data="0.0275 0.095 0.080"/>
    <numeric name="beaker_scale_pour" data="0.042 0.085 0"/>
  </custom>
  <default>
    <default class="env">
      <geom contype="7" conaffinity="7" friction="0.6 0.005 0.0001"/>
    </default>
    <default class="wall">
      <geom contype="7" conaffinity="7" friction="0.6 0.005 0.0001" rgba="0.75 0.88 0.95 0.15"/>
    </default>
    <default class="glass">
      <geom contype="7" conaffinity="7" friction="0.8 0.005 0.0001" rgba="0.85 0.92 0.98 0.35"/>
    </default>
    <default class="content">
      <geom type="cylinder" contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
  </default>
  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <material name="steel" rgba="0.7 0.72 0.75 1"/>
    <material name="shelf" rgba="0.9 0.9 0.88 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>

    <body name="glovebox" pos="0.75 0 0">
      <geom name="glovebox_stand" class="env" type="box" size="0.30 0.45 0.365" pos="0 0 0.365"
            material="steel"/>
      <geom name="glovebox_floor" class="env" type="box" size="0.30 0.45 0.01" pos="0 0 0.74"
            material="steel"/>
      <geom name="glovebox_back" class="wall" type="box" size="0.005 0.45 0.30" pos="0.295 0 1.05"/>
      <geom name="glovebox_left" class="wall" type="box" size="0.30 0.005 0.30" pos="0 0.445 1.05"/>
      <geom name="glovebox_right" class="wall" type="box" size="0.30 0.005 0.30"
            pos="0 -0.445 1.05"/>
      <geom name="glovebox_roof" class="wall" type="box" size="0.30 0.45 0.005" pos="0 0 1.345"/>
      <geom name="glovebox_shelf" class="env" type="box" size="0.08 0.15 0.025"
            pos="-0.07 0.27 0.775" material="shelf"/>
    </body>

    <body name="scale" pos="0.68 -0.20 0.76">
      <geom name="scale_base" class="env" type="box" size="0.06 0.06 0.01" material="steel"/>
      <body name="scale_pan" pos="0 0 0.01">
        <site name="scale_site" pos="0 0 0" size="0.005"/>
        <inertial pos="0 0 0.004" mass="0.05" diaginertia="4.2e-5 4.2e-5 8.3e-5"/>
        <geom name="scale_pan" class="env" type="box" size="0.05 0.05 0.004" pos="0 0 0.004"
              mass="0" rgba="0.3 0.3 0.3 1"/>
      </body>
    </body>

    <body name="beaker_a" pos="0.68 0.20 0.85">
      <freejoint name="beaker_a"/>
      <geom name="beaker_a_glass" class="glass" type="cylinder" size="0.03 0.05" mass="0.08"/>
      <site name="beaker_a_mouth" pos="0 0 0.05" size="0.004"/>
      <body name="beaker_a_content" pos="0 0 -0.045">
        <inertial pos="0 0 0.021" mass="0.10" diaginertia="3.4e-5 3.4e-5 3.8e-5"/>
        <geom name="beaker_a_content" class="content" size="0.0265 0.021" pos="0 0 0.021"
              rgba="0.1 0.65 0.6 0.85"/>
      </body>
    </body>
    <body name="beaker_b" pos="0.68 0.33 0.85">
      <freejoint name="beaker_b"/>
      <geom name="beaker_b_glass" class="glass" type="cylinder" size="0.03 0.05" mass="0.08"/>
      <site name="beaker_b_mouth" pos="0 0 0.05" size="0.004"/>
      <body name="beaker_b_content" pos="0 0 -0.045">
        <inertial pos="0 0 0.017" mass="0.08" diaginertia="2.3e-5 2.3e-5 3.0e-5"/>
        <geom name="beaker_b_content" class="content" size="0.0265 0.017" pos="0 0 0.017"
              rgba="0.25 0.25 0.3 0.9"/>
      </body>
    </body>
    <body name="beaker_scale" pos="0.68 -0.20 0.823">
      <freejoint name="beaker_scale"/>
      <geom name="beaker_scale_glass" class="glass" type="cylinder" size="0.045 0.045"
            mass="0.12"/>
      <site name="beaker_scale_mouth" pos="0 0 0.045" size="0.004"/>
      <body name="beaker_scale_content" pos="0 0 -0.040">
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <geom name="beaker_scale_content" class="content" size="0.041 0.00001"
              pos="0 0 0.00001" rgba="0.15 0.5 0.55 0.85"/>
      </body>
    </body>
  </worldbody>
  <sensor>
    <force name="scale_force" site="scale_site"/>
  </sensor>
</mujoco>
