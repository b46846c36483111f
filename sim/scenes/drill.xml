<!-- Drill scene (issue 4, scenario b; thesis §4.2.1, Fig. 4.20b): a 2 kg drill held at the
     robot's hand and a wall on the robot's left (+y) with a pilot hole. The robot's base origin
     starts at the world origin facing +x (sim.world.build_spec attaches MOCA there);
     robot_side.scenarios puts the hand on the drill by inverse kinematics and welds it.

     Drill (`drill`, free body, 2.0 kg): body frame = grasp point, world-aligned when placed
     at (0.50, 0.20, 1.00), 0.10 m to the side (-x) of the pilot hole: the operator first
     brings it along +x in front of the hole, then pierces along +y. The bit's axis is the body's +y axis through the grasp point, so a
     push along the bit makes no moment about the hand. Motor body (cylinder r 0.035 m along y,
     y -0.10 .. 0.08, 1.0 kg), pistol grip (0.35 kg) and battery (0.5 kg) below it, chuck
     (0.10 kg) and a 4 mm-radius bit (0.05 kg) ending at the site `drill_tip`, y = 0.224 m.
     Drill geoms are contype 2 / conaffinity 2: they touch the wall (7/7) and the base (2/2),
     not the hand that holds them (4/1) nor the floor (1/1). `drill` is declared graspable:
     build_spec adds the inactive weld `grasp_drill`.

     Wall (`wall`, static, frame at the pilot hole's mouth centre (0.60, 0.45, 0.98)): a panel
     0.10 m thick (y 0.45 .. 0.55), x 0.40 .. 1.00, z 0.50 .. 1.50, ahead of the base's front
     face (x = 0.36) so the base can slide along y without touching it. The pilot hole is a
     square countersink: four plates inclined 43.8 deg from the wall plane narrow the mouth
     from +-0.030 m (y = 0.45) to +-0.006 m at the hole bottom, the back plate at y = 0.475.
     Its centre line is z = 0.98 m, 2 cm BELOW the drill's commanded line of contact
     (z = 1.00 m): a compliant z lets the chamfer slide the bit down into the hole; a stiff z
     would have to be forced down by the chamfer (K_z x 0.02 m). Wall friction 0.3 (below
     tan 43.8 deg = 0.96, so the bit slides on the chamfer).

     Collision bits: environment 7/7 (floor 1/1, base 2/2, arm/hand 4/1 all touch it). -->
<mujoco model="drill">
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="230" elevation="-20"/>
  </visual>
  <custom>
    <!-- bodies that sim.world.build_spec gives an inactive hand weld (grasp_<body>) -->
    <text name="graspable" data="drill"/>
  </custom>
  <default>
    <default class="wall">
      <geom contype="7" conaffinity="7" friction="0.3 0.005 0.0001" material="plaster"/>
    </default>
    <default class="tool">
      <geom contype="2" conaffinity="2" friction="0.3 0.005 0.0001"/>
    </default>
  </default>
  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <material name="plaster" rgba="0.85 0.84 0.80 1"/>
    <material name="chamfer" rgba="0.70 0.62 0.55 1"/>
    <material name="drill" rgba="0.95 0.55 0.10 1"/>
    <material name="dark" rgba="0.15 0.15 0.15 1"/>
    <material name="steel" rgba="0.75 0.75 0.8 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>

    <body name="wall" pos="0.60 0.45 0.98">
      <site name="pilot_hole" pos="0 0 0" size="0.005" rgba="1 0 0 1"/>
      <!-- panel around a 0.06 x 0.06 m window (relative x, z in -0.03 .. 0.03) -->
      <geom name="wall_left" class="wall" type="box" size="0.085 0.05 0.50"
            pos="-0.115 0.05 0.02"/>
      <geom name="wall_right" class="wall" type="box" size="0.185 0.05 0.50"
            pos="0.215 0.05 0.02"/>
      <geom name="wall_below" class="wall" type="box" size="0.03 0.05 0.225"
            pos="0 0.05 -0.255"/>
      <geom name="wall_above" class="wall" type="box" size="0.03 0.05 0.245"
            pos="0 0.05 0.275"/>
      <!-- hole bottom: y 0.025 .. 0.10 relative -->
      <geom name="hole_bottom" class="wall" type="box" size="0.03 0.0375 0.03"
            pos="0 0.0625 0" material="chamfer"/>
      <!-- chamfer plates: inner faces on the lines from +-0.030 at y = 0 to +-0.006 at
           y = 0.025 (half-length 0.017328 m, 5 mm half-thickness, centre offset outwards) -->
      <geom name="chamfer_top" class="wall" type="box" size="0.03 0.017328 0.005"
            pos="0 0.015963 0.021607" axisangle="1 0 0 -43.8309" material="chamfer"/>
      <geom name="chamfer_bottom" class="wall" type="box" size="0.03 0.017328 0.005"
            pos="0 0.015963 -0.021607" axisangle="1 0 0 43.8309" material="chamfer"/>
      <geom name="chamfer_xpos" class="wall" type="box" size="0.005 0.017328 0.03"
            pos="0.021607 0.015963 0" axisangle="0 0 1 43.8309" material="chamfer"/>
      <geom name="chamfer_xneg" class="wall" type="box" size="0.005 0.017328 0.03"
            pos="-0.021607 0.015963 0" axisangle="0 0 1 -43.8309" material="chamfer"/>
    </body>

    <body name="drill" pos="0.50 0.20 1.00">
      <freejoint name="drill"/>
      <site name="drill_grasp" pos="0 0 0" size="0.008" rgba="0 1 0 1"/>
      <geom name="drill_motor" class="tool" type="cylinder" size="0.035 0.09"
            pos="0 -0.01 0" quat="0.70710678 0.70710678 0 0" mass="1.0" material="drill"/>
      <geom name="drill_grip" class="tool" type="box" size="0.018 0.025 0.07"
            pos="0 -0.06 -0.10" mass="0.35" material="dark"/>
      <geom name="drill_battery" class="tool" type="box" size="0.035 0.05 0.02"
            pos="0 -0.06 -0.19" mass="0.5" material="dark"/>
      <geom name="drill_chuck" class="tool" type="cylinder" size="0.02 0.02"
            pos="0 0.10 0" quat="0.70710678 0.70710678 0 0" mass="0.1" material="dark"/>
      <geom name="drill_bit" class="tool" type="capsule" size="0.004"
            fromto="0 0.12 0 0 0.22 0" mass="0.05" material="steel"/>
      <site name="drill_tip" pos="0 0.224 0" size="0.005" rgba="1 0 0 1"/>
    </body>
  </worldbody>
</mujoco>
