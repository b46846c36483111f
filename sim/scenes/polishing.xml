<!-- Collaborative polishing scene (thesis §4.1.2, Figs. 4.9–4.11): a polisher the
     hand holds and a rough wooden board in front of the robot, polished along a line with the
     pad pushed on it along x. The robot's base origin starts at the world origin facing +x.

     Polisher (`polisher`, free body, 1.0 kg): body frame = grasp point, placed at the EE's
     `home` pose (0.507, 0, 0.887) world-aligned, so `SimWorld.grasp("polisher")` right after
     `reset()` holds it with nothing moving (the hand at `home` points down and closes along
     world y across the 40 mm grip). Grip 0.15 kg (box 30 x 40 x 60 mm), motor housing 0.70 kg
     (cylinder r 40 mm along x, x 0..0.12 m, 70 mm below the grip), pad 0.15 kg (square
     100 x 100 mm, 20 mm thick, its face at x = +0.14 m of the body frame, 70 mm below the grip:
     world (0.647, 0, 0.817) at `home`). Site `polisher_pad`: the pad face's centre; site
     `polisher_push`: the worker's hand on the housing's back, on the pad's axis, so the
     worker's push along x makes no moment about the pad. Collision classes 2/2 like a held
     tool: it touches the board (7/7) and the base, not the hand that holds it, not the floor.
     Pad-wood friction 0.5.

     Board (`polish_surface`, static): rough wood, 30 mm thick, face at x = 0.70 m (normal -x,
     53 mm in front of the pad at `home`), y -0.35..0.35, z 0.55..1.15, on a frame behind it.
     Site `polish_surface_face` at the face's centre, its z axis out of the face (-x).

     sim.polishing.PolishingWorker: the worker's force on `polisher_push` and the pad's contact
     force on the board. -->
<mujoco model="polishing">
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="210" elevation="-20"/>
  </visual>
  <custom>
    <text name="graspable" data="polisher"/>
  </custom>
  <default>
    <default class="env">
      <geom contype="7" conaffinity="7" friction="0.5 0.005 0.0001"/>
    </default>
    <default class="tool">
      <geom contype="2" conaffinity="2" friction="0.5 0.005 0.0001"/>
    </default>
  </default>
  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <material name="wood" rgba="0.62 0.46 0.28 1"/>
    <material name="frame" rgba="0.35 0.35 0.38 1"/>
    <material name="tool" rgba="0.9 0.75 0.1 1"/>
    <material name="pad" rgba="0.25 0.25 0.25 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>

    <body name="polish_surface" pos="0.715 0 0.85">
      <geom name="polish_board" class="env" type="box" size="0.015 0.35 0.30" material="wood"/>
      <site name="polish_surface_face" pos="-0.015 0 0" quat="0.70710678 0 -0.70710678 0"
            size="0.01" rgba="1 0 0 1"/>
      <geom name="polish_frame_left" class="env" type="box" size="0.02 0.02 0.425"
            pos="0.035 0.33 -0.425" material="frame"/>
      <geom name="polish_frame_right" class="env" type="box" size="0.02 0.02 0.425"
            pos="0.035 -0.33 -0.425" material="frame"/>
      <geom name="polish_frame_foot" class="env" type="box" size="0.15 0.37 0.01"
            pos="0.10 0 -0.84" material="frame"/>
    </body>

    <body name="polisher" pos="0.50701957 0 0.88686956">
      <freejoint name="polisher"/>
      <geom name="polisher_grip" class="tool" type="box" size="0.015 0.02 0.03" mass="0.15"
            material="tool"/>
      <geom name="polisher_housing" class="tool" type="cylinder" size="0.04 0.06"
            pos="0.06 0 -0.07" quat="0.70710678 0 0.70710678 0" mass="0.70" material="tool"/>
      <geom name="polisher_pad" class="tool" type="box" size="0.01 0.05 0.05"
            pos="0.13 0 -0.07" mass="0.15" material="pad"/>
      <site name="polisher_pad" pos="0.14 0 -0.07" size="0.006" rgba="1 0 0 1"/>
      <site name="polisher_push" pos="0 0 -0.07" size="0.006" rgba="0 0 1 1"/>
    </body>
  </worldbody>
</mujoco>
