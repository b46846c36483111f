<!-- Material exploration scene (thesis §3.3.2, Fig. 3.12, Table 3.1): a container on a stand in
     front of the robot, divided into three compartments holding three materials; the hand
     holds a 27 cm metal stick. The robot's base origin starts at the world origin
     facing +x; the Panda's base is at (0.20, 0, 0.40), so the thesis' layout (Table 3.1, in
     the Panda's frame: x 0.36 .. 0.66, z about 0.10) is shifted by (+0.20, 0, +0.40).

     Container (`container`, a MOCAP body: scenarios may move it, e.g. to make the perception
     wrong for the fault experiment; its frame is the centre of the bottom plate's top face,
     (0.71, -0.03, 0.38) in the world). Interior x 0.56 .. 0.86 (0.30 m), y -0.36 .. 0.30,
     bottom at z = 0.38, walls 1 cm thick up to z = 0.53. Dividers (5 mm) at y = 0.09 and
     y = -0.15. Compartments, materials and drag coefficients (N s/m, see sim/SCENARIOS.md for
     how they were chosen):

       material 1, seeds          y  0.0925 ..  0.30   c = 250
       material 2, soil           y -0.1475 ..  0.0875 c = 455   ("watered": numeric water_soil)
       material 3, expanded clay  y -0.36   .. -0.1525 c = 325

     Each material fills its compartment from z = 0.38 to the surface z = 0.50 (12 cm). It is a
     viscous region (sim/drag.py): the box site drag_<material> and the numeric of the same
     name (c, 1 cm boundary ramp). The probe is the stick's tip (site tool_tip): only it
     feels the drag. The materials' visual boxes do not collide; the walls, the dividers and
     the bottom do (contype 7 / conaffinity 7: floor, base, arm, and the tool (2/2)).

     Tool: the thesis' 27 cm metal stick, held by the hand. It is mounted rigidly on the hand
     (numeric hand_tool = length, radius; sim.world.mount_hand_tool): a massless 5 mm capsule
     `tool` from the EE 0.27 m along the EE's z axis (the hand's pointing direction), its tip
     the site `tool_tip`, which is the drag probe. A free stick welded to the hand would bend
     at the weld (a soft constraint scaled by the stick's small inertia) under the drag's
     moment: 30 deg in soil (measured). Its geom is contype 2 / conaffinity 2: it touches the
     container and the stand, not the floor. -->
<mujoco model="materials">
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="200" elevation="-30"/>
  </visual>
  <custom>
    <numeric name="hand_tool" data="0.27 0.005"/>
    <text name="drag_probes" data="tool_tip"/>
    <numeric name="drag_seeds" data="250 0.01"/>
    <numeric name="drag_soil" data="455 0.01"/>
    <numeric name="drag_clay" data="325 0.01"/>
    <!-- the soil's coefficient after "watering" (a scenario sets it with
         SimWorld.drag.set_coefficient("soil", ...)); not a region: no drag_ prefix -->
    <numeric name="water_soil" data="502"/>
  </custom>
  <default>
    <default class="env">
      <geom contype="7" conaffinity="7" friction="0.5 0.005 0.0001"/>
    </default>
    <default class="material">
      <geom type="box" contype="0" conaffinity="0" group="1"/>
    </default>
    <default class="region">
      <site type="box" group="4" rgba="1 0 0 0.1"/>
    </default>
  </default>
  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <material name="plastic" rgba="0.25 0.45 0.35 1"/>
    <material name="stand" rgba="0.55 0.40 0.25 1"/>
    <material name="seeds" rgba="0.85 0.78 0.55 1"/>
    <material name="soil" rgba="0.30 0.20 0.12 1"/>
    <material name="clay" rgba="0.72 0.40 0.22 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>
    <body name="stand" pos="0.72 -0.03 0.18">
      <geom name="stand" class="env" type="box" size="0.18 0.37 0.18" material="stand"/>
    </body>

    <body name="container" pos="0.71 -0.03 0.38" mocap="true">
      <!-- bottom plate (z -0.02 .. 0) and walls (z -0.02 .. 0.15) -->
      <geom name="container_bottom" class="env" type="box" size="0.16 0.34 0.01"
            pos="0 0 -0.01" material="plastic"/>
      <geom name="wall_xneg" class="env" type="box" size="0.005 0.34 0.085"
            pos="-0.155 0 0.065" material="plastic"/>
      <geom name="wall_xpos" class="env" type="box" size="0.005 0.34 0.085"
            pos="0.155 0 0.065" material="plastic"/>
      <geom name="wall_yneg" class="env" type="box" size="0.15 0.005 0.085"
            pos="0 -0.335 0.065" material="plastic"/>
      <geom name="wall_ypos" class="env" type="box" size="0.15 0.005 0.085"
            pos="0 0.335 0.065" material="plastic"/>
      <geom name="divider_12" class="env" type="box" size="0.15 0.0025 0.085"
            pos="0 0.12 0.065" material="plastic"/>
      <geom name="divider_23" class="env" type="box" size="0.15 0.0025 0.085"
            pos="0 -0.12 0.065" material="plastic"/>
      <!-- the materials (visual) and their viscous regions (drag sites), z 0 .. 0.12 -->
      <geom name="seeds" class="material" size="0.15 0.10375 0.06" pos="0 0.22625 0.06"
            material="seeds"/>
      <geom name="soil" class="material" size="0.15 0.1175 0.06" pos="0 0 0.06"
            material="soil"/>
      <geom name="clay" class="material" size="0.15 0.10375 0.06" pos="0 -0.22625 0.06"
            material="clay"/>
      <site name="drag_seeds" class="region" size="0.15 0.10375 0.06" pos="0 0.22625 0.06"/>
      <site name="drag_soil" class="region" size="0.15 0.1175 0.06" pos="0 0 0.06"/>
      <site name="drag_clay" class="region" size="0.15 0.10375 0.06" pos="0 -0.22625 0.06"/>
    </body>

  </worldbody>
</mujoco>
