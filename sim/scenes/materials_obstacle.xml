<!-- The material scene with an unexpected obstacle (thesis Figs. 3.19-3.20): a rigid piece of
     wood inside material 1 (seeds), across the middle of the strokes' path. It is a static
     body of its own (it does not follow the container if a scenario moves it).

     Wood `wood`: a round log (cylinder, radius 4 cm, 12 cm long) lying along y, centred at
     (0.71, 0.19625, 0.43): across material 1's band (y 0.13625 .. 0.25625) at the container's
     centre line, its top at z = 0.47, 3 cm under the material's surface (z = 0.50), its bottom
     1 cm above the container's bottom. A stroke along +x with the tool's tip deeper than 3 cm
     meets its curved face, which pushes the tip back and up (a flat face would only push
     back). Collision class env (7/7): it touches the tool. -->
<mujoco model="materials_obstacle">
  <include file="materials.xml"/>
  <asset>
    <material name="wood" rgba="0.60 0.42 0.22 1"/>
  </asset>
  <worldbody>
    <body name="wood" pos="0.71 0.19625 0.43">
      <geom name="wood" type="cylinder" size="0.04 0.06" quat="0.70710678 0.70710678 0 0"
            contype="7" conaffinity="7" friction="0.3 0.005 0.0001" material="wood"/>
    </body>
  </worldbody>
</mujoco>
