<mujoco model="task_generalization">
  <include file="common/base.xml"/>
  <!-- scene-local: purely visual geoms (no contacts, no mass) -->
  <default>
    <default class="vis">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
  </default>
  <worldbody>
    <include file="common/tabletop.xml"/>
    <!-- cloth: 5x5 particle grid, 3.2 cm pitch, ~16 cm square. A 2D grid composite (MuJoCo 2.2.2)
         in the world body: elements clothB<i>_<j>, each with x, y, z slide joints, neighbours held
         at their spacing by equality-constrained tendons. Unlike the hinged cloth composite it
         bends along any line, diagonals included, as folding corners to the centre needs (the
         hinged cloth strains and drags: 6/20 four-corner folds against 19/20). The loader places it
         element by element. Spheres of 8 mm, so a corner can be pinched like a towel's. -->
    <composite type="grid" count="5 5 1" spacing="0.032" offset="0.2802 0.0798 -0.072" prefix="cloth">
      <geom size="0.008" mass="0.003" rgba="0.55 0.22 0.78 1" group="3" condim="3" friction="0.9 0.005 0.0001" solref="0.005 1" solimp="0.95 0.99 0.001"/>
      <joint kind="main" damping="0.001"/>
      <tendon kind="main" width="0.001"/>
      <skin rgba="0.55 0.22 0.78 1" inflate="0.003" subgrid="2"/>
    </composite>
    <!-- The towels stay hinged cloth composites (MuJoCo 2.2.2). Measured: with prefix="P" the
         composite's bodies are named PB<i>_<j> (i along the root body's x, j along y, 0..count-1), geoms PG<i>_<j>, joints PJ0_<i>_<j> and
         PJ1_<i>_<j> (2 hinges per element), skin PSkin. The body that contains <composite> must itself be
         named PB<i>_<j> for some grid element (any other name: "PB must be the beginning of root body
         name"); that element sits at the body's pos and the others hang off it as a tree. We name it the
         centre element PB<c>_<c>, c=(count-1)/2, so the body pos = cloth centre, and give it a freejoint
         named P (the loader moves the cloth through that freejoint). Capsules lie along the body's x;
         radius 8 mm so an edge element (1.6 cm) can be pinched by the closed gripper (1 cm). -->
    <!-- towel_a: 5x5 cloth, 2.6 cm pitch, ~13 cm square -->
    <body name="towel_aB2_2" pos="0.3711 -0.1891 -0.074" quat="0.9998 0 0 -0.0218">
      <freejoint name="towel_a"/>
      <composite type="cloth" count="5 5 1" spacing="0.026" flatinertia="0.01" prefix="towel_a">
        <geom type="capsule" size="0.006 0.0035" mass="0.003" rgba="0.5 0.78 1 1" group="3" condim="3" friction="0.9 0.005 0.0001" solref="0.005 1" solimp="0.95 0.99 0.001"/>
        <joint kind="main" damping="0.001"/>
        <skin rgba="0.5 0.78 1 1" inflate="0.003" subgrid="2"/>
      </composite>
    </body>
    <!-- towel_b: 5x5 cloth, 2.6 cm pitch, ~13 cm square -->
    <body name="towel_bB2_2" pos="0.1741 -0.1827 -0.074" quat="0.9812 0 0 -0.193">
      <freejoint name="towel_b"/>
      <composite type="cloth" count="5 5 1" spacing="0.026" flatinertia="0.01" prefix="towel_b">
        <geom type="capsule" size="0.006 0.0035" mass="0.003" rgba="1 0.55 0.1 1" group="3" condim="3" friction="0.9 0.005 0.0001" solref="0.005 1" solimp="0.95 0.99 0.001"/>
        <joint kind="main" damping="0.001"/>
        <skin rgba="1 0.55 0.1 1" inflate="0.003" subgrid="2"/>
      </composite>
    </body>
    <!-- plate: 11 cm, white with a coloured rim, 8 mm thick; octagon box collision. The region
         stands on its top face (z 0.008): what rests there is on the plate -->
    <body name="plate_a" pos="0.1826 0.2139 -0.08" childclass="object">
      <freejoint name="plate_a"/>
      <geom name="plate_a_col0" type="box" size="0.040 0.040 0.004" pos="0 0 0.004" mass="0.1" rgba="0.96 0.96 0.93 1" group="3"/>
      <geom name="plate_a_col1" type="box" size="0.040 0.040 0.004" pos="0 0 0.004" mass="0.1" rgba="0.96 0.96 0.93 1" quat="0.9239 0 0 0.3827" group="3"/>
      <geom name="plate_a" class="vis" type="cylinder" size="0.053 0.0036" pos="0 0 0.0036" rgba="0.45 0.75 0.45 1"/>
      <geom name="plate_a_top" class="vis" type="cylinder" size="0.0424 0.004" pos="0 0 0.0043" rgba="0.96 0.96 0.93 1"/>
      <site name="plate_a_region" type="cylinder" size="0.045 0.015" pos="0 0 0.023" rgba="0 1 0 0" group="4"/>
    </body>
    <!-- plate: 11 cm, white with a coloured rim, 8 mm thick; octagon box collision. The region
         stands on its top face (z 0.008): what rests there is on the plate -->
    <body name="plate_b" pos="0.4427 0.167 -0.08" childclass="object">
      <freejoint name="plate_b"/>
      <geom name="plate_b_col0" type="box" size="0.040 0.040 0.004" pos="0 0 0.004" mass="0.1" rgba="0.96 0.96 0.93 1" group="3"/>
      <geom name="plate_b_col1" type="box" size="0.040 0.040 0.004" pos="0 0 0.004" mass="0.1" rgba="0.96 0.96 0.93 1" quat="0.9239 0 0 0.3827" group="3"/>
      <geom name="plate_b" class="vis" type="cylinder" size="0.053 0.0036" pos="0 0 0.0036" rgba="0.9 0.45 0.5 1"/>
      <geom name="plate_b_top" class="vis" type="cylinder" size="0.0424 0.004" pos="0 0 0.0043" rgba="0.96 0.96 0.93 1"/>
      <site name="plate_b_region" type="cylinder" size="0.045 0.015" pos="0 0 0.023" rgba="0 1 0 0" group="4"/>
    </body>
    <!-- spoon: handle along local -x (1.6 cm wide, 1.4 cm tall, pinched across y), bowl end at +x; 10 cm -->
    <body name="spoon_a" pos="0.1741 -0.0355 -0.08" quat="0.1007 0 0 0.9949" childclass="object">
      <freejoint name="spoon_a"/>
      <geom name="spoon_a_handle" type="box" size="0.032 0.008 0.007" pos="-0.018 0 0.007" mass="0.025" rgba="0.76 0.78 0.82 1"/>
      <geom name="spoon_a_bowl_col" type="box" size="0.018 0.013 0.005" pos="0.03 0 0.005" mass="0.012" rgba="0.76 0.78 0.82 1" group="3"/>
      <geom name="spoon_a_bowl" class="vis" type="ellipsoid" size="0.022 0.016 0.006" pos="0.03 0 0.006" rgba="0.76 0.78 0.82 1"/>
      <site name="spoon_a_grasp" pos="-0.028 0 0.026" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
    <!-- spoon: handle along local -x (1.6 cm wide, 1.4 cm tall, pinched across y), bowl end at +x; 10 cm -->
    <body name="spoon_b" pos="0.3958 -0.0366 -0.08" quat="0.9543 0 0 0.2988" childclass="object">
      <freejoint name="spoon_b"/>
      <geom name="spoon_b_handle" type="box" size="0.032 0.008 0.007" pos="-0.018 0 0.007" mass="0.025" rgba="0.15 0.35 0.9 1"/>
      <geom name="spoon_b_bowl_col" type="box" size="0.018 0.013 0.005" pos="0.03 0 0.005" mass="0.012" rgba="0.15 0.35 0.9 1" group="3"/>
      <geom name="spoon_b_bowl" class="vis" type="ellipsoid" size="0.022 0.016 0.006" pos="0.03 0 0.006" rgba="0.15 0.35 0.9 1"/>
      <site name="spoon_b_grasp" pos="-0.028 0 0.026" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
  </worldbody>
</mujoco>
