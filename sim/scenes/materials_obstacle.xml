<!-- The material scene with an unexpected obstacle (thesis Figs. 3.19-3.20): a rigid wooden
     block inside material 1 (seeds), in the middle of the strokes' path. It is a static body
     of its own (it does not follow the container if a scenario moves it).

     Block `wood`: x 0.68 .. 0.74 (centre 0.71, the container's centre line), y 0.13625 ..
     0.25625 (centred on material 1), z 0.38 .. 0.47: on the container's bottom, its top 3 cm
     under the material's surface (z = 0.50). A stroke with the stick's tip deeper than 3 cm
     meets it. Collision class env (7/7): it touches the stick. -->
<mujoco model="materials_obstacle">
  <include file="materials.xml"/>
  <asset>
    <material name="wood" rgba="0.60 0.42 0.22 1"/>
  </asset>
  <worldbody>
    <body name="wood" pos="0.71 0.19625 0.425">
      <geom name="wood" type="box" size="0.03 0.06 0.045" contype="7" conaffinity="7"
            friction="0.5 0.005 0.0001" material="wood"/>
    </body>
  </worldbody>
</mujoco>
