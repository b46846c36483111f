<!--
  The MOCA-MAN admittance handle's robot side (thesis §4.1.1, Fig. 4.3: mounting part A and
  magnetic clamp part B), for scenes that declare <text name="hand_mount" data="ft_handle"/>.
  sim.partner.mount_handle attaches this file to MOCA's `hand` body so that the body frame
  `ft_handle` IS the F/T sensor frame Σ_FT: 210 mm along -y of Σ_EE (the `ee` site), with
  Σ_EE's orientation. Not part of sim/models/moca.xml: the controller's Pinocchio model does not
  carry the handle (a payload the robot side may add).

  Mass: the whole device, 0.47 kg (sensor, clamp, brace: the thesis' figure), is lumped in the
  body beyond the sensor, CoM 60 mm along -y of Σ_FT: the same numbers as the handle model's
  defaults (devices/ft_handle/model.py, HandleConfig mass/com), so its weight compensation is
  exact on this sensor. The bracket from the flange to the sensor is drawn but massless.
  Inertia: a 70 x 120 x 100 mm box of 0.47 kg about the CoM.
  Collisions: none (contype 0): the handle is an extension link beside the hand and the scenes
  keep it clear of objects; a collision model would only add contacts with the case it carries.

  Sensor: `handle_force` / `handle_torque` on site `handle_ft` measure the wrench the hand
  exerts on this body (MuJoCo's force/torque sensor); sim.partner.FtHandle.wrench() reports the
  opposite, the wrench the handle side applies to the sensor (what a real sensor reads: its
  weight and the human's pull).
  Site `handle_clamp`: the clamp face (magnets), 70 mm along -y of Σ_FT, Σ_FT's orientation;
  the human's wearable part seats there (sim.partner.MagneticClamp).
-->
<mujoco model="ft_handle">
  <compiler angle="radian" inertiafromgeom="false"/>
  <default>
    <default class="handle_visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
  </default>
  <worldbody>
    <body name="ft_handle">
      <inertial pos="0 -0.06 0" mass="0.47" diaginertia="9.6e-4 5.8e-4 7.6e-4"/>
      <site name="handle_ft" pos="0 0 0" size="0.008" rgba="1 0 0 1"/>
      <site name="handle_clamp" pos="0 -0.07 0" size="0.006" rgba="0 0 1 1"/>
      <!-- mounting part A: from the flange (0.1034 m up Σ_EE's -z, 0.21 m back along +y) -->
      <geom name="handle_bracket" class="handle_visual" type="capsule" size="0.012"
            fromto="0 0.17 -0.085 0 0.0 -0.085" rgba="0.3 0.3 0.32 1"/>
      <geom name="handle_post" class="handle_visual" type="capsule" size="0.012"
            fromto="0 0 -0.085 0 0 -0.015" rgba="0.3 0.3 0.32 1"/>
      <!-- ATI Mini-45 (45 mm diameter), its axis along y -->
      <geom name="handle_sensor" class="handle_visual" type="cylinder" size="0.0225 0.008"
            pos="0 -0.008 0" quat="0.70710678 0.70710678 0 0" rgba="0.75 0.75 0.78 1"/>
      <!-- clamp part B with its three disk magnets on the clamp face -->
      <geom name="handle_clamp_body" class="handle_visual" type="box" size="0.035 0.027 0.035"
            pos="0 -0.043 0" rgba="0.2 0.35 0.6 1"/>
      <geom name="handle_magnet1" class="handle_visual" type="cylinder" size="0.006 0.002"
            pos="0 -0.071 0.018" quat="0.70710678 0.70710678 0 0" rgba="0.6 0.6 0.6 1"/>
      <geom name="handle_magnet2" class="handle_visual" type="cylinder" size="0.006 0.002"
            pos="0.0156 -0.071 -0.009" quat="0.70710678 0.70710678 0 0" rgba="0.6 0.6 0.6 1"/>
      <geom name="handle_magnet3" class="handle_visual" type="cylinder" size="0.006 0.002"
            pos="-0.0156 -0.071 -0.009" quat="0.70710678 0.70710678 0 0" rgba="0.6 0.6 0.6 1"/>
    </body>
  </worldbody>
  <sensor>
    <force name="handle_force" site="handle_ft"/>
    <torque name="handle_torque" site="handle_ft"/>
  </sensor>
</mujoco>
