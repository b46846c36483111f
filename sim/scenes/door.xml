<!-- Door scene (issue 4, scenario a; thesis §4.2.1, Fig. 4.20a): a closet in front of the robot
     with one door on a vertical hinge. The robot's base origin starts at the world origin facing
     +x (sim.world.build_spec attaches MOCA there); robot_side.scenarios puts the hand on the
     handle by inverse kinematics.

     Door (FIXED parameters of the issue): leaf 0.50 m wide (y -0.05 .. 0.45), 0.02 m thick,
     1.40 m tall (z 0.05 .. 1.45), 8 kg in total (leaf 7.8 kg + handle grip 0.2 kg). Hinge
     `door_hinge`: vertical axis through (0.70, 0.45) on the leaf's outer face, axis -z so that
     the angle is positive when the door opens towards the robot (-x); frictionloss 20 N m,
     damping 1 N m s/rad, return spring 2 N m/rad with springref 0 (closed), range 0 .. 110 deg
     (MJCF angles are in degrees here; stiffness and damping are per radian).
     Handle: a vertical bar (`door_handle` body, grip axis at (0.62, 0.00, 1.00) when closed,
     i.e. 0.45 m from the hinge axis and 0.08 m in front of the leaf) on a frictionless
     swivel `door_handle_swivel` about the bar's axis: a hand gripping a round bar can roll
     about it. The grasp is a weld between `hand` and `door_handle` (build_spec adds it,
     inactive, because this file declares `door_handle` graspable) created at the current
     relative pose by SimWorld.grasp; the bar and its posts are visual only (contype 0), the
     leaf and the carcass collide with the robot.

     Closet carcass (static): x 0.722 .. 1.22 behind the leaf (2 mm gap), y -0.05 .. 0.45,
     z 0.03 .. 1.47. Base front face at x = 0.36 when the base is at the origin: if the base
     does not move, the leaf's free edge (0.50 m from the hinge) reaches it at
     asin(0.34 / 0.50) = 42.8 deg, where it is at y = 0.45 - 0.50 cos(42.8 deg) = 0.08 m (over
     the chassis, |y| <= 0.305 m).

     Collision bits: environment 7/7 (floor 1/1, base 2/2, arm/hand 4/1 all touch it). -->
<mujoco model="door">
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="210" elevation="-25"/>
  </visual>
  <custom>
    <!-- bodies that sim.world.build_spec gives an inactive hand weld (grasp_<body>) -->
    <text name="graspable" data="door_handle"/>
  </custom>
  <default>
    <default class="env">
      <geom contype="7" conaffinity="7" friction="1 0.005 0.0001"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" mass="0"/>
    </default>
  </default>
  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <material name="carcass" rgba="0.80 0.78 0.72 1"/>
    <material name="leaf" rgba="0.55 0.40 0.25 1"/>
    <material name="metal" rgba="0.7 0.7 0.75 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>

    <body name="closet" pos="0.971 0.20 0">
      <geom name="closet_side_r" class="env" type="box" size="0.249 0.01 0.72"
            pos="0 -0.24 0.75" material="carcass"/>
      <geom name="closet_side_l" class="env" type="box" size="0.249 0.01 0.72"
            pos="0 0.24 0.75" material="carcass"/>
      <geom name="closet_top" class="env" type="box" size="0.249 0.23 0.01"
            pos="0 0 1.46" material="carcass"/>
      <geom name="closet_bottom" class="env" type="box" size="0.249 0.23 0.01"
            pos="0 0 0.04" material="carcass"/>
      <geom name="closet_back" class="env" type="box" size="0.01 0.23 0.71"
            pos="0.239 0 0.75" material="carcass"/>
    </body>

    <!-- door frame origin on the hinge axis, at the floor -->
    <body name="door" pos="0.70 0.45 0">
      <!-- friction as a stiff constraint (solref 5 ms, solimp 0.99..0.999): below 20 N m the
           door sticks (creep < 0.05 deg/s) instead of creeping at ~1 deg/s with MuJoCo's
           default soft friction; the friction value itself is the issue's 20 N m -->
      <joint name="door_hinge" type="hinge" axis="0 0 -1" range="0 110"
             frictionloss="20" damping="1" stiffness="2" springref="0"
             solreffriction="0.005 1" solimpfriction="0.99 0.999 0.001"/>
      <geom name="door_leaf" class="env" type="box" size="0.01 0.25 0.70"
            pos="0.01 -0.25 0.75" mass="7.8" material="leaf"/>
      <geom name="door_handle_post_top" class="visual" type="cylinder" size="0.008 0.04"
            pos="-0.04 -0.45 1.07" quat="0.70710678 0 0.70710678 0" material="metal"/>
      <geom name="door_handle_post_bottom" class="visual" type="cylinder" size="0.008 0.04"
            pos="-0.04 -0.45 0.93" quat="0.70710678 0 0.70710678 0" material="metal"/>
      <body name="door_handle" pos="-0.08 -0.45 1.00">
        <joint name="door_handle_swivel" type="hinge" axis="0 0 1"/>
        <geom name="door_handle_bar" class="visual" type="capsule" size="0.012 0.075"
              material="metal"/>
        <inertial pos="0 0 0" mass="0.2" diaginertia="0.0004 0.0004 0.00002"/>
        <site name="door_handle" pos="0 0 0" size="0.01" rgba="1 0.5 0 1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
