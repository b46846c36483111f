<!-- Synthetic standing operator for devices.mocap.synthetic (NOT the robot's simulation).
     75 kg, 1.75 m; segment masses from Dempster's fractions as tabulated by Winter (2009) -
     deliberately not de Leva's, so the estimator's model is not the ground truth's.
     Z-up, x forward, y left. Root: pelvis (free joint); feet are boxes on the floor, the only
     colliding geoms. Every hinge is held by a position servo (kp N m/rad, kv N m s/rad). -->
<mujoco model="synthetic_operator">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.00125" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <default>
    <joint damping="5" armature="0.05"/>
    <geom contype="0" conaffinity="0" rgba="0.7 0.6 0.5 1"/>
    <position kp="4000" kv="800" ctrlrange="-1.6 1.6"/>
    <default class="arm">
      <position kp="600" kv="30"/>
    </default>
    <default class="foot">
      <geom type="box" size="0.125 0.045 0.03" contype="1" conaffinity="1" friction="1.0 0.01 0.001"
            solref="0.005 1" solimp="0.95 0.99 0.001" rgba="0.3 0.3 0.3 1"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1" contype="1" conaffinity="1" rgba="0.8 0.8 0.8 1"/>
    <body name="pelvis" pos="0 0 0.93">
      <freejoint name="root"/>
      <geom name="pelvis" type="capsule" fromto="0 -0.1 0.03 0 0.1 0.03" size="0.09" mass="10.6"/>
      <site name="pelvis" pos="0 0 0"/>
      <body name="torso" pos="0 0 0.05">
        <joint name="lumbar_pitch" axis="0 1 0" range="-0.6 0.6"/>
        <joint name="lumbar_roll" axis="1 0 0" range="-0.4 0.4"/>
        <geom name="torso" type="capsule" fromto="0 0 0.08 0 0 0.36" size="0.13" mass="26.6"/>
        <site name="neck" pos="0 0 0.47"/>
        <geom name="head" type="sphere" pos="0 0 0.6" size="0.1" mass="6.08"/>
        <site name="head_top" pos="0 0 0.72"/>
        <body name="l_upper_arm" pos="0 0.19 0.38">
          <joint name="l_shoulder_flex" axis="0 -1 0" range="-0.5 3.0"/>
          <joint name="l_shoulder_abd" axis="1 0 0" range="-0.2 3.0"/>
          <site name="l_shoulder" pos="0 0 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.29" size="0.04" mass="2.1"/>
          <body name="l_forearm" pos="0 0 -0.29">
            <joint name="l_elbow" axis="0 -1 0" range="0 2.5"/>
            <site name="l_elbow" pos="0 0 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.26" size="0.035" mass="1.2"/>
            <site name="l_wrist" pos="0 0 -0.26"/>
            <geom type="capsule" fromto="0 0 -0.27 0 0 -0.34" size="0.03" mass="0.45"/>
            <site name="l_hand" pos="0 0 -0.33"/>
          </body>
        </body>
        <body name="r_upper_arm" pos="0 -0.19 0.38">
          <joint name="r_shoulder_flex" axis="0 -1 0" range="-0.5 3.0"/>
          <joint name="r_shoulder_abd" axis="-1 0 0" range="-0.2 3.0"/>
          <site name="r_shoulder" pos="0 0 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 -0.29" size="0.04" mass="2.1"/>
          <body name="r_forearm" pos="0 0 -0.29">
            <joint name="r_elbow" axis="0 -1 0" range="0 2.5"/>
            <site name="r_elbow" pos="0 0 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 -0.26" size="0.035" mass="1.2"/>
            <site name="r_wrist" pos="0 0 -0.26"/>
            <geom type="capsule" fromto="0 0 -0.27 0 0 -0.34" size="0.03" mass="0.45"/>
            <site name="r_hand" pos="0 0 -0.33"/>
          </body>
        </body>
      </body>
      <body name="l_thigh" pos="0 0.1 0">
        <joint name="l_hip_pitch" axis="0 1 0" range="-1 1"/>
        <joint name="l_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
        <site name="l_hip" pos="0 0 0"/>
        <geom type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.07" mass="7.5"/>
        <body name="l_shank" pos="0 0 -0.42">
          <joint name="l_knee" axis="0 1 0" range="-0.05 2"/>
          <site name="l_knee" pos="0 0 0"/>
          <geom type="capsule" fromto="0 0 -0.02 0 0 -0.40" size="0.05" mass="3.49"/>
          <body name="l_foot" pos="0 0 -0.43">
            <joint name="l_ankle_pitch" axis="0 1 0" range="-0.6 0.6"/>
            <joint name="l_ankle_roll" axis="1 0 0" range="-0.4 0.4"/>
            <site name="l_ankle" pos="0 0 0"/>
            <geom name="l_foot" class="foot" pos="0.07 0 -0.05" mass="1.09"/>
            <site name="l_heel" pos="-0.055 0 -0.05"/>
            <site name="l_toe" pos="0.195 0 -0.05"/>
          </body>
        </body>
      </body>
      <body name="r_thigh" pos="0 -0.1 0">
        <joint name="r_hip_pitch" axis="0 1 0" range="-1 1"/>
        <joint name="r_hip_roll" axis="1 0 0" range="-0.5 0.5"/>
        <site name="r_hip" pos="0 0 0"/>
        <geom type="capsule" fromto="0 0 -0.03 0 0 -0.39" size="0.07" mass="7.5"/>
        <body name="r_shank" pos="0 0 -0.42">
          <joint name="r_knee" axis="0 1 0" range="-0.05 2"/>
          <site name="r_knee" pos="0 0 0"/>
          <geom type="capsule" fromto="0 0 -0.02 0 0 -0.40" size="0.05" mass="3.49"/>
          <body name="r_foot" pos="0 0 -0.43">
            <joint name="r_ankle_pitch" axis="0 1 0" range="-0.6 0.6"/>
            <joint name="r_ankle_roll" axis="1 0 0" range="-0.4 0.4"/>
            <site name="r_ankle" pos="0 0 0"/>
            <geom name="r_foot" class="foot" pos="0.07 0 -0.05" mass="1.09"/>
            <site name="r_heel" pos="-0.055 0 -0.05"/>
            <site name="r_toe" pos="0.195 0 -0.05"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="lumbar_pitch" joint="lumbar_pitch"/>
    <position name="lumbar_roll" joint="lumbar_roll"/>
    <position name="l_shoulder_flex" joint="l_shoulder_flex" class="arm" ctrlrange="-0.5 3.0"/>
    <position name="l_shoulder_abd" joint="l_shoulder_abd" class="arm" ctrlrange="-0.2 3.0"/>
    <position name="l_elbow" joint="l_elbow" class="arm" ctrlrange="0 2.5"/>
    <position name="r_shoulder_flex" joint="r_shoulder_flex" class="arm" ctrlrange="-0.5 3.0"/>
    <position name="r_shoulder_abd" joint="r_shoulder_abd" class="arm" ctrlrange="-0.2 3.0"/>
    <position name="r_elbow" joint="r_elbow" class="arm" ctrlrange="0 2.5"/>
    <position name="l_hip_pitch" joint="l_hip_pitch"/>
    <position name="l_hip_roll" joint="l_hip_roll"/>
    <position name="l_knee" joint="l_knee"/>
    <position name="l_ankle_pitch" joint="l_ankle_pitch"/>
    <position name="l_ankle_roll" joint="l_ankle_roll"/>
    <position name="r_hip_pitch" joint="r_hip_pitch"/>
    <position name="r_hip_roll" joint="r_hip_roll"/>
    <position name="r_knee" joint="r_knee"/>
    <position name="r_ankle_pitch" joint="r_ankle_pitch"/>
    <position name="r_ankle_roll" joint="r_ankle_roll"/>
  </actuator>
</mujoco>
