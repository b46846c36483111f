<!-- Co-carrying scene (thesis §4.1.1, Fig. 4.6): a simulated human partner, the
     MOCA-MAN F/T handle on the hand, a 3.1 kg carrying case on a table and a goal table.

     Layout (world, m; MOCA's base origin starts at the world origin facing +x, sim.world.
     build_spec attaches it there). Distances are horizontal, from MOCA's start:
     - human: the wearable part (the tracked wrist marker) starts at (0, 0.6, 0.95), 0.60 m to
       MOCA's left; the torso stands at (-0.30, 0.75), facing +x (the right forearm reaches
       forward). At `home` the handle points to MOCA's left (Σ_EE's -y is world +y): the clamp
       face is at (0.507, 0.28, 0.887), 0.60 m from the wrist, so MOCA has to come to the human.
     - case: centre (0.80, 0), 0.80 m ahead, on table T1 (top 0.6 x 0.8 m at z 0.70, x 0.55..1.15,
       y -0.40..0.40); long side (0.44 m) along x; its top handle's centre, the body frame and
       grip point, at (0.80, 0, 0.87); the hand closes across the bar (along y) as at `home`.
     - goal: site `goal` at (0.80, -2.6833, 0.70) on table T2 (same size, y -3.08..-2.28),
       2.80 m from the start: the carry is a 2.68 m sideways walk along -y, the human following
       on MOCA's +y side; nothing stands between the tables (the base's front face is 0.19 m
       short of T1 at the start).

     Case (`case`, free body, 3.1 kg): shell 0.44 x 0.34 x 0.14 m, 3.0 kg (solid-box inertia),
     and the top handle 0.1 kg (a bar of r 12 mm and 0.12 m along x on two posts, 30 mm above
     the lid). Only the shell collides (class env 7/7: table, floor, the robot's base and arm).
     `case` is declared graspable (build_spec adds the inactive weld `grasp_case`).

     Human (sim/partner.py): `human` is a mocap torso, visual only. `human_wrist` is the wrist
     with the wearable part (arm brace and clamp plate, part C), a 1.0 kg rigid body (the hand
     and forearm's effective mass at the wrist; inertia diag(4, 4, 2) g m^2) on three world
     slides and a ball joint, gravity-compensated (gravcomp 1: the human holds their own arm
     up). Its body frame is the wearable part's clamp face; when seated it coincides with the
     handle's `handle_clamp` site. The arm is an impedance about the intended wrist pose
     (custom numeric `human_arm`): K_t 500 N/m (human arm endpoint stiffness, relaxed posture:
     a few hundred N/m), D_t 31.3 N s/m (damping ratio 0.7 on 1 kg), K_r 10 N m/rad,
     D_r 0.28 N m s/rad (0.7 on 4 g m^2). Nothing of the human collides.

     The handle (`hand_mount` = ft_handle, sim/models/ft_handle.xml) and the magnetic clamp
     (weld `magnetic_clamp` between `ft_handle` and `human_wrist`) are added by build_spec. -->
<mujoco model="co_carry">
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-25"/>
  </visual>
  <custom>
    <text name="graspable" data="case"/>
    <text name="hand_mount" data="ft_handle"/>
    <numeric name="human_arm" data="500 31.3 10 0.28"/>
    <!-- wrist start: x y z, then the quaternion w x y z (pi about x: Σ_FT's orientation at
         `home`, so seating is a translation) -->
    <numeric name="human_wrist_start" data="0 0.6 0.95 0 1 0 0"/>
  </custom>
  <default>
    <default class="env">
      <geom contype="7" conaffinity="7" friction="0.6 0.005 0.0001"/>
    </default>
    <default class="human">
      <geom contype="0" conaffinity="0" group="1" mass="0" rgba="0.85 0.7 0.55 1"/>
    </default>
  </default>
  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="grid" texture="grid" texuniform="true" texrepeat="5 5" reflectance="0.1"/>
    <material name="wood" rgba="0.55 0.40 0.25 1"/>
    <material name="case" rgba="0.12 0.12 0.14 1"/>
    <material name="cloth" rgba="0.2 0.3 0.55 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"/>

    <!-- T1: the case's table -->
    <body name="table_case" pos="0.85 0 0">
      <geom name="table_case_top" class="env" type="box" size="0.3 0.4 0.02" pos="0 0 0.68"
            material="wood"/>
      <geom name="table_case_leg1" class="env" type="box" size="0.025 0.025 0.33"
            pos="0.26 0.36 0.33" material="wood"/>
      <geom name="table_case_leg2" class="env" type="box" size="0.025 0.025 0.33"
            pos="0.26 -0.36 0.33" material="wood"/>
      <geom name="table_case_leg3" class="env" type="box" size="0.025 0.025 0.33"
            pos="-0.26 0.36 0.33" material="wood"/>
      <geom name="table_case_leg4" class="env" type="box" size="0.025 0.025 0.33"
            pos="-0.26 -0.36 0.33" material="wood"/>
    </body>
    <!-- T2: the goal table; the goal is the case's footprint centre on it -->
    <body name="table_goal" pos="0.85 -2.6833 0">
      <geom name="table_goal_top" class="env" type="box" size="0.3 0.4 0.02" pos="0 0 0.68"
            material="wood"/>
      <geom name="table_goal_leg1" class="env" type="box" size="0.025 0.025 0.33"
            pos="0.26 0.36 0.33" material="wood"/>
      <geom name="table_goal_leg2" class="env" type="box" size="0.025 0.025 0.33"
            pos="0.26 -0.36 0.33" material="wood"/>
      <geom name="table_goal_leg3" class="env" type="box" size="0.025 0.025 0.33"
            pos="-0.26 0.36 0.33" material="wood"/>
      <geom name="table_goal_leg4" class="env" type="box" size="0.025 0.025 0.33"
            pos="-0.26 -0.36 0.33" material="wood"/>
      <site name="goal" pos="-0.05 0 0.70" size="0.02" rgba="0 0.8 0 1"/>
    </body>

    <!-- the carrying case: body frame = the top handle's grip point -->
    <body name="case" pos="0.80 0 0.87">
      <freejoint name="case"/>
      <geom name="case_shell" class="env" type="box" size="0.22 0.17 0.07" pos="0 0 -0.10"
            mass="3.0" material="case"/>
      <geom name="case_handle" type="capsule" size="0.012" fromto="-0.06 0 0 0.06 0 0"
            mass="0.1" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
      <geom name="case_post1" type="box" size="0.008 0.008 0.015" pos="0.06 0 -0.015"
            mass="0" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
      <geom name="case_post2" type="box" size="0.008 0.008 0.015" pos="-0.06 0 -0.015"
            mass="0" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
      <site name="case_bottom" pos="0 0 -0.17" size="0.01"/>
    </body>

    <!-- the human: a torso for show (mocap) ... -->
    <body name="human" mocap="true" pos="-0.30 0.75 0">
      <geom name="human_legs" class="human" type="capsule" size="0.09" fromto="0 0 0.09 0 0 0.85"
            material="cloth"/>
      <geom name="human_torso" class="human" type="capsule" size="0.15" fromto="0 0 0.95 0 0 1.35"
            material="cloth"/>
      <geom name="human_head" class="human" type="sphere" size="0.11" pos="0 0 1.65"/>
      <geom name="human_upper_arm" class="human" type="capsule" size="0.045"
            fromto="0 -0.18 1.40 0.05 -0.16 1.08" material="cloth"/>
    </body>
    <!-- ... and the wrist with the wearable part (part C); frame = its clamp face -->
    <body name="human_wrist" pos="0 0 0" gravcomp="1">
      <joint name="human_wrist_x" type="slide" axis="1 0 0"/>
      <joint name="human_wrist_y" type="slide" axis="0 1 0"/>
      <joint name="human_wrist_z" type="slide" axis="0 0 1"/>
      <joint name="human_wrist_rot" type="ball"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.004 0.004 0.002"/>
      <geom name="human_brace_plate" class="human" type="box" size="0.035 0.004 0.035"
            pos="0 -0.004 0" rgba="0.2 0.35 0.6 1"/>
      <geom name="human_brace" class="human" type="box" size="0.04 0.03 0.045" pos="0 -0.038 0"
            rgba="0.25 0.25 0.28 1"/>
      <geom name="human_forearm" class="human" type="capsule" size="0.035"
            fromto="0 -0.05 0 -0.25 -0.05 0"/>
      <geom name="human_hand" class="human" type="box" size="0.05 0.02 0.045" pos="0.09 -0.05 0"/>
      <site name="human_wrist_marker" pos="0 -0.07 0" size="0.008" rgba="1 1 0 1"/>
    </body>
  </worldbody>
</mujoco>
