<!-- Debris removal scene (thesis §3.3.1, Figs. 3.6-3.8): two stick-like debris in front of a
     door, lying on a low platform in front of the robot (the robot's base origin starts at the
     world origin facing +x; base front face at x = 0.36).

     Platform `platform`: static, x 0.50 .. 0.95, y -0.45 .. 0.45, top at z = 0.40.
     Door `door_panel`: static panel x 1.00 .. 1.04, y -0.50 .. 0.50, z 0 .. 2.0.

     Debris (free bodies, graspable; body frame = the plank's centre = the grip point; planks
     along y, 5 cm (x) by 4 cm (z)):
       debris_heavy: 2.0 kg, 0.60 m long, centre (0.62, 0.10, 0.42)
       debris_light: 0.7 kg, 0.45 m long, centre (0.76, -0.05, 0.42)
     Debris geoms are contype 2 / conaffinity 2: they rest on the platform and touch the door
     and the base, not the hand (4/1) nor the floor (1/1).

     Interaction fields (Fig. 3.4: a cylinder around each debris' axis, radius the size of the
     hand's fingers): cylinder sites field_debris_heavy / field_debris_light on the debris
     bodies (they move with the debris, as the vision tracks it), radius 0.10 m, half length
     the plank's half length, axis the site's z = the plank's y. A scenario builds its
     expectancy regions from them (SimWorld.site_box). -->
<mujoco model="debris">
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="150" elevation="-25"/>
  </visual>
  <custom>
    <text name="graspable" data="debris_heavy debris_light"/>
  </custom>
  <default>
    <default class="env">
      <geom contype="7" conaffinity="7" friction="0.8 0.005 0.0001"/>
    </default>
    <default class="debris">
      <geom type="box" contype="2" conaffinity="2" friction="0.8 0.005 0.0001"/>
    </default>
    <default class="field">
      <site type="cylinder" group="4" rgba="1 0 0 0.1" quat="0.70710678 -0.70710678 0 0"/>
    </default>
  </default>
  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <material name="concrete" rgba="0.6 0.6 0.58 1"/>
    <material name="door" rgba="0.45 0.30 0.18 1"/>
    <material name="rubble" rgba="0.50 0.35 0.25 1"/>
    <material name="rubble_light" rgba="0.70 0.60 0.45 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>
    <body name="platform" pos="0.725 0 0.20">
      <geom name="platform" class="env" type="box" size="0.225 0.45 0.20" material="concrete"/>
    </body>
    <body name="door_panel" pos="1.02 0 1.0">
      <geom name="door_panel" class="env" type="box" size="0.02 0.50 1.0" material="door"/>
    </body>
    <body name="debris_heavy" pos="0.62 0.10 0.42">
      <freejoint name="debris_heavy"/>
      <geom name="debris_heavy" class="debris" size="0.025 0.30 0.02" mass="2.0"
            material="rubble"/>
      <site name="field_debris_heavy" class="field" size="0.10 0.30"/>
    </body>
    <body name="debris_light" pos="0.76 -0.05 0.42">
      <freejoint name="debris_light"/>
      <geom name="debris_light" class="debris" size="0.025 0.225 0.02" mass="0.7"
            material="rubble_light"/>
      <site name="field_debris_light" class="field" size="0.10 0.225"/>
    </body>
  </worldbody>
</mujoco>
