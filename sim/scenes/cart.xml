<!-- Cart scene (issue 10 §7; thesis §3.3.4, Figs. 3.32 and 3.35): a small pallet jack in front
     of the robot, which grips its tiller and pulls it along a path with a turn. The robot's
     base origin starts at the world origin facing +x (sim.world.build_spec attaches MOCA
     there); robot_side.scenarios puts the hand on the grip by inverse kinematics and welds it.

     The jack is the thesis' bicycle model (Fig. 3.32) built from real contacts, not a kinematic
     constraint: a rigid chassis `cart` (free joint) whose frame is at the centre of the fixed
     rear axle, x forward (the direction of travel; world -x at the start), on three wheels.

     Non-holonomic wheels, honestly and cheaply: each wheel is a sphere (radius 0.06 m) on a
     hinge about its axle. Rolling along the wheel's heading is the hinge turning (with spin
     damping 0.05 N m s/rad and frictionloss 0.2 N m: about 3.3 N breakaway and 2.5 N of
     rolling resistance per wheel at 0.17 m/s); any sideways motion of a wheel is sliding on the
     floor, resisted by Coulomb friction mu = 1 (condim 3) times the wheel's load (about 130 N
     on each rear wheel), far more than the arm pulls: the rear axle cannot slip sideways
     (Eq. 3.34, ydot_PJ = 0), and the chassis turns about the instantaneous centre of rotation
     set by the steered front wheel (Eq. 3.35). One sphere-plane contact per wheel: three
     contacts per step. A sphere has no contact patch, so the wheels do not scrub when steered.

     Rear axle: wheels at y = +-0.25 m. Front: a fork `cart_fork` on a vertical steering hinge
     `cart_steer` (damping 0.5 N m s/rad, frictionloss 0.3 N m) at x = L = 1.0 m (the wheelbase)
     carrying the front wheel. Tiller `cart_tiller` on the fork, on a pivot `cart_tiller_pivot`
     about the fork's y axis 0.20 m above the wheel centre (spring 60 N m/rad to its design
     angle, damping 2 N m s/rad; the pivot lets the hand's height and pitch tilt the tiller
     instead of lifting the front wheel, as on a real pallet jack), leaning 35 deg forward, 0.85 m
     long; the grip `cart_grip` (graspable: build_spec adds the inactive weld `grasp_cart_grip`)
     at its end, world (0.652, 0, 0.956) at the start. Steering the tiller steers the front
     wheel: the hand's yaw sets the steering angle gamma, as with the thesis' jack.

     Masses: chassis 40 kg (a scaled pallet jack: the thesis' Tractel Pioneer is 87 kg; this one
     the Panda can pull), wheels 1 kg each, fork 1 kg, tiller 1.5 kg, grip 0.3 kg.

     Collision bits: wheels 1/1 (the floor only: the robot's base is 2/2, the arm 4/1, which
     they never reach), chassis 2/2 (it touches the robot's base, not the floor or the arm),
     tiller and grip none (0/0: the hand holds them through the weld). -->
<mujoco model="cart">
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="200" elevation="-30"/>
  </visual>
  <custom>
    <!-- bodies that sim.world.build_spec gives an inactive hand weld (grasp_<body>) -->
    <text name="graspable" data="cart_grip"/>
  </custom>
  <default>
    <default class="wheel">
      <geom type="sphere" size="0.06" mass="1.0" contype="1" conaffinity="1" condim="3"
            friction="1 0.005 0.0001" material="rubber"/>
      <joint type="hinge" axis="0 1 0" damping="0.05" frictionloss="0.2"/>
    </default>
    <default class="cart_visual">
      <geom contype="0" conaffinity="0"/>
    </default>
  </default>
  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <material name="frame" rgba="0.85 0.20 0.15 1"/>
    <material name="rubber" rgba="0.12 0.12 0.12 1"/>
    <material name="metal" rgba="0.7 0.7 0.75 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>

    <!-- rear axle centre at (2.14, 0) on the wheel centres' height, x forward = world -x -->
    <body name="cart" pos="2.14 0 0.06" euler="0 0 180">
      <freejoint name="cart"/>
      <site name="cart_rear_axle" pos="0 0 0" size="0.01" rgba="1 1 0 1"/>
      <geom name="cart_chassis" type="box" size="0.55 0.27 0.04" pos="0.45 0 0.06" mass="40"
            contype="2" conaffinity="2" material="frame"/>
      <body name="cart_wheel_left" pos="0 0.25 0">
        <joint name="cart_wheel_left" class="wheel"/>
        <geom name="cart_wheel_left" class="wheel"/>
      </body>
      <body name="cart_wheel_right" pos="0 -0.25 0">
        <joint name="cart_wheel_right" class="wheel"/>
        <geom name="cart_wheel_right" class="wheel"/>
      </body>
      <body name="cart_fork" pos="1.0 0 0">
        <joint name="cart_steer" type="hinge" axis="0 0 1" damping="0.5" frictionloss="0.3"/>
        <geom name="cart_fork" class="cart_visual" type="box" size="0.03 0.08 0.06"
              pos="0 0 0.08" mass="1.0" material="metal"/>
        <body name="cart_front_wheel" pos="0 0 0">
          <joint name="cart_front_wheel" class="wheel"/>
          <geom name="cart_front_wheel" class="wheel"/>
        </body>
        <body name="cart_tiller" pos="0 0 0.20">
          <geom name="cart_tiller" class="cart_visual" type="capsule" size="0.015"
                fromto="0 0 0 0.488 0 0.696" mass="1.5" material="frame"/>
          <body name="cart_grip" pos="0.488 0 0.696">
            <site name="cart_grip" pos="0 0 0" size="0.008" rgba="0 1 0 1"/>
            <geom name="cart_grip" class="cart_visual" type="capsule" size="0.016"
                  fromto="0 -0.12 0 0 0.12 0" mass="0.3" material="rubber"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
