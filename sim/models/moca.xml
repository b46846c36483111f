<!--
  MOCA: Franka Emika Panda (7 DoF, torque-controlled) on an omnidirectional
  Robotnik SUMMIT-XL STEEL base (3 DoF, velocity-controlled), one-actuator hand.
  Written for the hitl toolkit (see sim/README.md for facts and sources).

  Conventions
  - SI units, radians. World Z-up. q = (base_x, base_y, base_yaw, panda_joint1..7)
    plus two hand finger slides (finger_left, finger_right) that the controller's
    Pinocchio model locks at 0 (open).
  - Exactly ONE top body under <worldbody> (Pinocchio's MJCF parser builds only
    the first one). Scenes add floor/tables/objects via mujoco.MjSpec (sim/world.py).
  - Base frame "base": origin on the floor under the footprint centre, x forward.
    base_x / base_y slide along WORLD x / y (they precede the hinge), base_yaw turns
    about the base origin; the base velocity actuators are therefore world-frame
    (vx, vy, wz).
  - Base: box footprint 0.72 x 0.61 m, top at z = 0.40 m, mass 120 kg (assumed:
    steel chassis + batteries; heavy on purpose). Base geoms do not collide with the
    floor (contype 2 / conaffinity 2 vs floor 1/1) but collide with scene objects.
  - Arm: panda_link0 mounted on the base top, front half, at (0.20, 0, 0.40) in the
    base frame, no rotation. Kinematics = franka_ros URDF (Craig DH: d1 0.333,
    d3 0.316, a4 0.0825, a5 -0.0825, d5 0.384, a7 0.088, flange 0.107); zero = arm
    straight up (Franka convention). Joint limits = franka_ros joint_limits.yaml.
    Inertials = Gaz et al. 2019 (franka_ros inertial.yaml). No damping/armature/friction
    on arm joints (Pinocchio 4.1 reads armature into M but ignores damping in nle; zero
    keeps MuJoCo and the controller's model identical).
  - Collision bits: floor 1/1, base 2/2, arm + hand 4/1 (no self-collision, no
    collision with the base, collide with floor and objects), scene objects 7/7.
  - Hand: palm 0.6 kg + 2 fingers x 0.05 kg = 0.70 kg. Both fingers are coupled by
    an equality (left = right) and driven by ONE position actuator "hand" on the
    tendon hand_synergy = 12.5 (q_left + q_right): ctrl 0 = open (8 cm gap),
    1 = closed. Each finger slides 0..0.04 m towards the hand's centre line.
-->
<mujoco model="moca">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <option timestep="0.001" integrator="implicitfast">
    <flag autoreset="disable"/>
  </option>

  <default>
    <default class="moca">
      <joint damping="0" armature="0" frictionloss="0"/>
      <default class="base_geom">
        <geom contype="2" conaffinity="2" rgba="0.25 0.25 0.28 1"/>
      </default>
      <default class="arm_geom">
        <geom contype="4" conaffinity="1" rgba="0.92 0.93 0.93 1" friction="1 0.005 0.0001"/>
      </default>
      <default class="finger">
        <joint type="slide" axis="0 -1 0" range="0 0.04" damping="15"/>
        <geom contype="4" conaffinity="1" rgba="0.2 0.2 0.2 1" friction="1.5 0.01 0.0001"
              condim="4"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" childclass="moca">
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1"/>
      <!-- 120 kg solid box 0.72 x 0.61 x 0.40 m, CoM at z = 0.20 m -->
      <inertial mass="120" pos="0 0 0.2" diaginertia="5.321 6.784 8.905"/>
      <geom name="base_chassis" class="base_geom" type="box" size="0.36 0.305 0.19"
            pos="0 0 0.21"/>
      <geom name="base_wheel_fl" class="base_geom" type="cylinder" size="0.11 0.04"
            pos="0.24 0.345 0.11" quat="1 1 0 0" rgba="0.1 0.1 0.1 1"/>
      <geom name="base_wheel_fr" class="base_geom" type="cylinder" size="0.11 0.04"
            pos="0.24 -0.345 0.11" quat="1 1 0 0" rgba="0.1 0.1 0.1 1"/>
      <geom name="base_wheel_rl" class="base_geom" type="cylinder" size="0.11 0.04"
            pos="-0.24 0.345 0.11" quat="1 1 0 0" rgba="0.1 0.1 0.1 1"/>
      <geom name="base_wheel_rr" class="base_geom" type="cylinder" size="0.11 0.04"
            pos="-0.24 -0.345 0.11" quat="1 1 0 0" rgba="0.1 0.1 0.1 1"/>
      <site name="base_site" pos="0 0 0" size="0.01"/>
      <!-- mast camera: 1.5 m above the top plate, behind the arm, pitched 42 deg down towards
           the workspace in front (the optical axis meets the table top height z = 0.70 m at
           x = 1.08 m, near the table centre); image right = base -y -->
      <camera name="camera_base" mode="fixed" pos="-0.25 0 1.9" fovy="60"
              xyaxes="0 -1 0 0.66913 0 0.74314"/>

      <!-- Panda arm, link0 on the base top, front half -->
      <body name="panda_link0" pos="0.2 0 0.4">
        <inertial mass="0.629769" pos="-0.041018 -0.00014 0.049974"
                  fullinertia="0.00315 0.00388 0.004285 8.2904e-7 0.00015 8.2299e-6"/>
        <geom name="link0_c0" class="arm_geom" type="cylinder" size="0.06 0.07" pos="0 0 0.07"/>
        <geom name="link0_c1" class="arm_geom" type="capsule" size="0.06"
              fromto="-0.09 0 0.06 -0.06 0 0.06"/>
        <body name="panda_link1" pos="0 0 0.333">
          <joint name="panda_joint1" axis="0 0 1" range="-2.8973 2.8973"/>
          <inertial mass="4.970684" pos="0.003875 0.002081 -0.04762"
                    fullinertia="0.70337 0.70661 0.0091170 -0.00013900 0.0067720 0.019169"/>
          <geom name="link1_c" class="arm_geom" type="capsule" size="0.06"
                fromto="0 0 -0.333 0 0 -0.05"/>
          <body name="panda_link2" quat="1 -1 0 0">
            <joint name="panda_joint2" axis="0 0 1" range="-1.7628 1.7628"/>
            <inertial mass="0.646926" pos="-0.003141 -0.02872 0.003495"
                      fullinertia="0.0079620 2.8110e-2 2.5995e-2 -3.925e-3 1.0254e-2 7.04e-4"/>
            <geom name="link2_c" class="arm_geom" type="capsule" size="0.06"
                  fromto="0 0 -0.06 0 0 0.06"/>
            <geom name="link2_c1" class="arm_geom" type="capsule" size="0.06"
                  fromto="0 0 0 0 -0.2 0"/>
            <body name="panda_link3" pos="0 -0.316 0" quat="1 1 0 0">
              <joint name="panda_joint3" axis="0 0 1" range="-2.8973 2.8973"/>
              <inertial mass="3.228604" pos="2.7518e-2 3.9252e-2 -6.6502e-2"
                        fullinertia="3.7242e-2 3.6155e-2 1.083e-2 -4.761e-3 -1.1396e-2 -1.2805e-2"/>
              <geom name="link3_c" class="arm_geom" type="capsule" size="0.06"
                    fromto="0 0 -0.22 0 0 -0.07"/>
              <body name="panda_link4" pos="0.0825 0 0" quat="1 1 0 0">
                <joint name="panda_joint4" axis="0 0 1" range="-3.0718 -0.0698"/>
                <inertial mass="3.587895" pos="-5.317e-2 1.04419e-1 2.7454e-2"
                          fullinertia="2.5853e-2 1.9552e-2 2.8323e-2 7.796e-3 -1.332e-3 8.641e-3"/>
                <geom name="link4_c" class="arm_geom" type="capsule" size="0.06"
                      fromto="0 0 -0.06 0 0 0.06"/>
                <geom name="link4_c1" class="arm_geom" type="capsule" size="0.055"
                      fromto="-0.04 0.05 0 -0.0825 0.12 0"/>
                <body name="panda_link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                  <joint name="panda_joint5" axis="0 0 1" range="-2.8973 2.8973"/>
                  <inertial mass="1.225946" pos="-1.1953e-2 4.1065e-2 -3.8437e-2"
                            fullinertia="3.5549e-2 2.9474e-2 8.627e-3 -2.117e-3 -4.037e-3 2.29e-4"/>
                  <geom name="link5_c0" class="arm_geom" type="capsule" size="0.06"
                        fromto="0 0 -0.31 0 0 -0.21"/>
                  <geom name="link5_c1" class="arm_geom" type="capsule" size="0.025"
                        fromto="0 0.08 -0.2 0 0.08 -0.06"/>
                  <body name="panda_link6" quat="1 1 0 0">
                    <joint name="panda_joint6" axis="0 0 1" range="-0.0175 3.7525"/>
                    <inertial mass="1.666555" pos="6.0149e-2 -1.4117e-2 -1.0517e-2"
                              fullinertia="1.964e-3 4.354e-3 5.433e-3 1.09e-4 -1.158e-3 3.41e-4"/>
                    <geom name="link6_c" class="arm_geom" type="capsule" size="0.05"
                          fromto="0 0 -0.07 0 0 0.01"/>
                    <geom name="link6_c1" class="arm_geom" type="capsule" size="0.045"
                          fromto="0 0 0 0.088 0 0"/>
                    <body name="panda_link7" pos="0.088 0 0" quat="1 1 0 0">
                      <joint name="panda_joint7" axis="0 0 1" range="-2.8973 2.8973"/>
                      <inertial mass="7.35522e-01" pos="1.0517e-2 -4.252e-3 6.1597e-2"
                                fullinertia="1.2516e-2 1.0027e-2 4.815e-3 -4.28e-4 -1.196e-3 -7.41e-4"/>
                      <geom name="link7_c" class="arm_geom" type="capsule" size="0.04"
                            fromto="0 0 -0.06 0 0 0.08"/>
                      <!-- flange (franka link8) at z = 0.107; hand rotated -pi/4 about z
                           like the Franka hand -->
                      <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343">
                        <inertial mass="0.6" pos="0 0 0.035" diaginertia="0.0018 0.00036 0.0018"/>
                        <site name="ft_sensor" pos="0 0 0" size="0.01" rgba="1 0 0 1"/>
                        <site name="ee" pos="0 0 0.1034" size="0.01" rgba="0 1 0 1"/>
                        <!-- wrist camera beside the palm (+x side, 6 cm off the hand axis,
                             5 cm out from the flange), looking along the hand z tilted 25 deg
                             towards the axis (the optical axis crosses it 7.5 cm past the EE):
                             the finger tips at the bottom of the image; image right = hand +y -->
                        <camera name="camera_wrist" mode="fixed" pos="0.06 0 0.05" fovy="58"
                                xyaxes="0 1 0 0.90631 0 0.42262"/>
                        <geom name="hand_mount" class="arm_geom" type="cylinder" size="0.045 0.005"
                              pos="0 0 0.005" rgba="0.2 0.2 0.2 1"/>
                        <geom name="hand_palm" class="arm_geom" type="box" size="0.03 0.09 0.03"
                              pos="0 0 0.035"/>
                        <body name="finger_left" pos="0 0 0.065">
                          <joint name="finger_left" class="finger"/>
                          <inertial mass="0.05" pos="0 0.048 0.027"
                                    diaginertia="1.3e-5 1.4e-5 2.7e-6"/>
                          <geom name="finger_left_pad" class="finger" type="box"
                                size="0.01 0.008 0.027" pos="0 0.048 0.027"/>
                        </body>
                        <body name="finger_right" pos="0 0 0.065" quat="0 0 0 1">
                          <joint name="finger_right" class="finger"/>
                          <inertial mass="0.05" pos="0 0.048 0.027"
                                    diaginertia="1.3e-5 1.4e-5 2.7e-6"/>
                          <geom name="finger_right_pad" class="finger" type="box"
                                size="0.01 0.008 0.027" pos="0 0.048 0.027"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- synergy length 0 (open) .. 1 (closed) -->
    <fixed name="hand_synergy">
      <joint joint="finger_left" coef="12.5"/>
      <joint joint="finger_right" coef="12.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="finger_coupling" joint1="finger_left" joint2="finger_right"
           polycoef="0 1 0 0 0" solref="0.005 1"/>
  </equality>

  <actuator>
    <!-- base velocity interface, world-frame (vx, vy, wz); tau = m_eff / kv ~ 5 ms -->
    <velocity name="base_vx" joint="base_x" kv="30000" ctrlrange="-2 2" forcerange="-4000 4000"/>
    <velocity name="base_vy" joint="base_y" kv="30000" ctrlrange="-2 2" forcerange="-4000 4000"/>
    <velocity name="base_wz" joint="base_yaw" kv="3000" ctrlrange="-3 3" forcerange="-1000 1000"/>
    <!-- Panda joint torques [N m] -->
    <motor name="panda_tau1" joint="panda_joint1" ctrlrange="-87 87"/>
    <motor name="panda_tau2" joint="panda_joint2" ctrlrange="-87 87"/>
    <motor name="panda_tau3" joint="panda_joint3" ctrlrange="-87 87"/>
    <motor name="panda_tau4" joint="panda_joint4" ctrlrange="-87 87"/>
    <motor name="panda_tau5" joint="panda_joint5" ctrlrange="-12 12"/>
    <motor name="panda_tau6" joint="panda_joint6" ctrlrange="-12 12"/>
    <motor name="panda_tau7" joint="panda_joint7" ctrlrange="-12 12"/>
    <!-- hand: ctrl 0 = open .. 1 = closed; finger force = 12.5 * actuator force -->
    <position name="hand" tendon="hand_synergy" kp="8" ctrlrange="0 1" forcerange="-4 4"/>
  </actuator>

  <sensor>
    <!-- wrench the arm (link7) applies on the hand subtree, in the ft_sensor site frame,
         about the site point; sim.world.SimWorld.ft_wrench_world() turns it into F_ext -->
    <force name="ft_force" site="ft_sensor"/>
    <torque name="ft_torque" site="ft_sensor"/>
  </sensor>

  <keyframe>
    <!-- Franka ready pose, fingers open -->
    <key name="home"
         qpos="0 0 0  0 -0.785 0 -2.356 0 1.571 0.785  0 0"/>
  </keyframe>
</mujoco>
