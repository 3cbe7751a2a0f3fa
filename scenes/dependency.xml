<mujoco model="dependency">
  <include file="common/base.xml"/>
  <!-- scene-local: purely visual geoms (no contacts, no mass) -->
  <default>
    <default class="vis">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
  </default>
  <worldbody>
    <include file="common/tabletop.xml"/>
    <!-- Cabinet (static, dark wood): front face at x = 0.33, occupies x 0.33..0.51, y 0.10..0.27, z -0.08..0.02.
         The drawer slides out toward the robot (-x) by up to 0.10 m; keep other objects out of
         x > 0.19 where y > 0.085 (the opened drawer and its handle). -->
    <body name="cabinet" childclass="fixture">
      <geom name="cabinet_bottom" type="box" pos="0.42 0.185 -0.075" size="0.09 0.085 0.005" rgba="0.45 0.26 0.12 1"/>
      <geom name="cabinet_top" type="box" pos="0.42 0.185 0.015" size="0.09 0.085 0.005" rgba="0.45 0.26 0.12 1"/>
      <geom name="cabinet_side0" type="box" pos="0.42 0.105 -0.03" size="0.09 0.005 0.04" rgba="0.45 0.26 0.12 1"/>
      <geom name="cabinet_side1" type="box" pos="0.42 0.265 -0.03" size="0.09 0.005 0.04" rgba="0.45 0.26 0.12 1"/>
      <geom name="cabinet_back" type="box" pos="0.505 0.185 -0.03" size="0.005 0.075 0.04" rgba="0.45 0.26 0.12 1"/>
    </body>
    <!-- Drawer: slide joint drawer_slide along -x (0 = closed, 0.10 = open toward the robot).
         Inside 15 x 13 cm, 4.4 cm deep walls; when open the front 9.6 cm of it is in front of the
         cabinet (reachable from above). Handle: a 3.2 cm bar, 1.6 cm wide in y, on the front face. -->
    <body name="drawer" pos="0.33 0.185 -0.07">
      <joint name="drawer_slide" type="slide" axis="-1 0 0" range="0 0.10" damping="15" frictionloss="0.5" armature="0.05" solreflimit="0.02 1"/>
      <geom name="drawer_front" type="box" pos="0.003 0 0.0395" size="0.007 0.074 0.0385" rgba="0.8 0.55 0.28 1" mass="0.08" condim="4" friction="1 0.01 0.001"/>
      <geom name="drawer_floor" type="box" pos="0.089 0 0.003" size="0.079 0.072 0.003" rgba="0.8 0.55 0.28 1" mass="0.08" condim="4" friction="1 0.01 0.001"/>
      <geom name="drawer_side0" type="box" pos="0.089 -0.069 0.028" size="0.079 0.003 0.022" rgba="0.8 0.55 0.28 1" mass="0.03" condim="4" friction="1 0.01 0.001"/>
      <geom name="drawer_side1" type="box" pos="0.089 0.069 0.028" size="0.079 0.003 0.022" rgba="0.8 0.55 0.28 1" mass="0.03" condim="4" friction="1 0.01 0.001"/>
      <geom name="drawer_back" type="box" pos="0.165 0 0.028" size="0.003 0.066 0.022" rgba="0.8 0.55 0.28 1" mass="0.02" condim="4" friction="1 0.01 0.001"/>
      <geom name="drawer_handle" type="box" pos="-0.02 0 0.044" size="0.016 0.008 0.009" rgba="0.85 0.65 0.15 1" mass="0.02" condim="4" friction="1 0.01 0.001"/>
      <site name="drawer_handle" pos="-0.022 0 0.044" size="0.005" rgba="1 0 1 0.6" group="4"/>
      <!-- the inside: from the floor's top to the walls' top, between the walls -->
      <site name="drawer_region" type="box" pos="0.086 0 0.028" size="0.076 0.066 0.022" rgba="0 1 0 0" group="4"/>
    </body>
    <!-- mushroom: beige stem + brown cap, 4.1 cm tall, pinched across the 3.3 cm cap -->
    <body name="mushroom" pos="0.3942 0.1666 -0.064" quat="0.7189 0 0 0.6951" childclass="object">
      <freejoint name="mushroom"/>
      <geom name="mushroom_stem_col0" type="box" size="0.0115 0.0115 0.012" pos="0 0 0.012" mass="0.007" rgba="0.93 0.84 0.66 1" group="3"/>
      <geom name="mushroom_stem_col1" type="box" size="0.0115 0.0115 0.012" pos="0 0 0.012" mass="0.007" rgba="0.93 0.84 0.66 1" quat="0.9239 0 0 0.3827" group="3"/>
      <geom name="mushroom_cap_col0" type="box" size="0.0165 0.0165 0.008" pos="0 0 0.031" mass="0.006" rgba="0.5 0.3 0.14 1" group="3"/>
      <geom name="mushroom_cap_col1" type="box" size="0.0165 0.0165 0.008" pos="0 0 0.031" mass="0.006" rgba="0.5 0.3 0.14 1" quat="0.9239 0 0 0.3827" group="3"/>
      <geom name="mushroom_stem" class="vis" type="cylinder" size="0.012 0.013" pos="0 0 0.013" rgba="0.93 0.84 0.66 1"/>
      <geom name="mushroom_cap" class="vis" type="ellipsoid" size="0.018 0.018 0.0115" pos="0 0 0.03" rgba="0.5 0.3 0.14 1"/>
      <site name="mushroom_grasp" pos="0 0 0.03" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
    <!-- Cloth composite (MuJoCo 2.2.2), measured: with prefix="P" the composite's bodies are named
         PB<i>_<j> (i along the root body's x, j along y, 0..count-1), geoms PG<i>_<j>, joints PJ0_<i>_<j> and
         PJ1_<i>_<j> (2 hinges per element), skin PSkin. The body that contains <composite> must itself be
         named PB<i>_<j> for some grid element (any other name: "PB must be the beginning of root body
         name"); that element sits at the body's pos and the others hang off it as a tree. We name it the
         centre element PB<c>_<c>, c=(count-1)/2, so the body pos = cloth centre, and give it a freejoint
         named P (the loader moves the cloth through that freejoint). Capsules lie along the body's x;
         radius 8 mm so an edge element (1.6 cm) can be pinched by the closed gripper (1 cm). -->
    <!-- towel: 5x5 cloth, 2.8 cm pitch, ~14 cm square -->
    <body name="towelB2_2" pos="0.296 -0.0686 -0.074">
      <freejoint name="towel"/>
      <composite type="cloth" count="5 5 1" spacing="0.028" flatinertia="0.01" prefix="towel">
        <geom type="capsule" size="0.006 0.0045" mass="0.003" rgba="0.5 0.78 1 1" group="3" condim="3" friction="0.9 0.005 0.0001" solref="0.005 1" solimp="0.95 0.99 0.001"/>
        <joint kind="main" damping="0.001"/>
        <skin rgba="0.5 0.78 1 1" inflate="0.003" subgrid="2"/>
      </composite>
    </body>
    <!-- bell pepper: red, 3.6 cm across, 5.3 cm tall incl. stem; octagonal box collision -->
    <body name="bell_pepper" pos="0.3155 -0.0558 -0.064" quat="0.5099 0 0 -0.8602" childclass="object">
      <freejoint name="bell_pepper"/>
      <geom name="bell_pepper_col0" type="box" size="0.0175 0.0175 0.019" pos="0 0 0.019" mass="0.025" rgba="0.86 0.07 0.05 1" group="3"/>
      <geom name="bell_pepper_col1" type="box" size="0.0175 0.0175 0.019" pos="0 0 0.019" mass="0.025" rgba="0.86 0.07 0.05 1" quat="0.9239 0 0 0.3827" group="3"/>
      <geom name="bell_pepper_body" class="vis" type="ellipsoid" size="0.0195 0.0195 0.021" pos="0 0 0.021" rgba="0.86 0.07 0.05 1"/>
      <geom name="bell_pepper_calyx" class="vis" type="ellipsoid" size="0.008 0.008 0.003" pos="0 0 0.041" rgba="0.2 0.55 0.15 1"/>
      <geom name="bell_pepper_stem" class="vis" type="cylinder" size="0.0035 0.006" pos="0 0 0.047" rgba="0.2 0.55 0.15 1"/>
      <site name="bell_pepper_grasp" pos="0 0 0.027" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
    <!-- pot: dark grey, 11 cm inside, 6.3 cm tall, two side handles. pot_region is the inside: a
         cylinder from the floor's top (z 0.008) to the rim (z 0.063), 5.4 cm in radius -->
    <body name="pot" pos="0.4109 -0.1891 -0.08" childclass="object">
      <freejoint name="pot"/>
      <geom name="pot_col0" type="box" size="0.0382 0.0382 0.004" pos="0 0 0.004" mass="0.07875" rgba="0.22 0.22 0.24 1"/>
      <geom name="pot_col1" type="box" size="0.0382 0.0382 0.004" pos="0 0 0.004" mass="0.07875" rgba="0.22 0.22 0.24 1" quat="0.9239 0 0 0.3827"/>
      <geom name="pot_wall0" type="box" size="0.003 0.0117 0.0275" pos="0.058 0 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="1 0 0 0"/>
      <geom name="pot_wall1" type="box" size="0.003 0.0117 0.0275" pos="0.0536 0.0222 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="0.9808 0 0 0.1951"/>
      <geom name="pot_wall2" type="box" size="0.003 0.0117 0.0275" pos="0.041 0.041 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="0.9239 0 0 0.3827"/>
      <geom name="pot_wall3" type="box" size="0.003 0.0117 0.0275" pos="0.0222 0.0536 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="0.8315 0 0 0.5556"/>
      <geom name="pot_wall4" type="box" size="0.003 0.0117 0.0275" pos="0 0.058 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="0.7071 0 0 0.7071"/>
      <geom name="pot_wall5" type="box" size="0.003 0.0117 0.0275" pos="-0.0222 0.0536 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="0.5556 0 0 0.8315"/>
      <geom name="pot_wall6" type="box" size="0.003 0.0117 0.0275" pos="-0.041 0.041 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="0.3827 0 0 0.9239"/>
      <geom name="pot_wall7" type="box" size="0.003 0.0117 0.0275" pos="-0.0536 0.0222 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="0.1951 0 0 0.9808"/>
      <geom name="pot_wall8" type="box" size="0.003 0.0117 0.0275" pos="-0.058 0 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="0 0 0 1"/>
      <geom name="pot_wall9" type="box" size="0.003 0.0117 0.0275" pos="-0.0536 -0.0222 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="-0.1951 0 0 0.9808"/>
      <geom name="pot_wall10" type="box" size="0.003 0.0117 0.0275" pos="-0.041 -0.041 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="-0.3827 0 0 0.9239"/>
      <geom name="pot_wall11" type="box" size="0.003 0.0117 0.0275" pos="-0.0222 -0.0536 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="-0.5556 0 0 0.8315"/>
      <geom name="pot_wall12" type="box" size="0.003 0.0117 0.0275" pos="-0 -0.058 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="-0.7071 0 0 0.7071"/>
      <geom name="pot_wall13" type="box" size="0.003 0.0117 0.0275" pos="0.0222 -0.0536 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="-0.8315 0 0 0.5556"/>
      <geom name="pot_wall14" type="box" size="0.003 0.0117 0.0275" pos="0.041 -0.041 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="-0.9239 0 0 0.3827"/>
      <geom name="pot_wall15" type="box" size="0.003 0.0117 0.0275" pos="0.0536 -0.0222 0.0355" mass="0.012" rgba="0.22 0.22 0.24 1" quat="-0.9808 0 0 0.1951"/>
      <geom name="pot_handle0" type="box" size="0.01 0.005 0.004" pos="0 0.066 0.055" mass="0.01" rgba="0.1 0.1 0.1 1"/>
      <geom name="pot_handle1" type="box" size="0.01 0.005 0.004" pos="0 -0.066 0.055" mass="0.01" rgba="0.1 0.1 0.1 1"/>
      <site name="pot_region" type="cylinder" size="0.054 0.0275" pos="0 0 0.0355" rgba="0 1 0 0" group="4"/>
    </body>
    <!-- plate: 11 cm, white with a coloured rim, 8 mm thick; octagon box collision. The region
         stands on its top face (z 0.008): what rests there is on the plate -->
    <body name="plate" pos="0.4347 -0.0142 -0.08" childclass="object">
      <freejoint name="plate"/>
      <geom name="plate_col0" type="box" size="0.049 0.049 0.004" pos="0 0 0.004" mass="0.1" rgba="0.96 0.96 0.93 1" group="3"/>
      <geom name="plate_col1" type="box" size="0.049 0.049 0.004" pos="0 0 0.004" mass="0.1" rgba="0.96 0.96 0.93 1" quat="0.9239 0 0 0.3827" group="3"/>
      <geom name="plate" class="vis" type="cylinder" size="0.053 0.0036" pos="0 0 0.0036" rgba="0.45 0.75 0.45 1"/>
      <geom name="plate_top" class="vis" type="cylinder" size="0.0424 0.004" pos="0 0 0.0043" rgba="0.96 0.96 0.93 1"/>
      <site name="plate_region" type="cylinder" size="0.048 0.015" pos="0 0 0.023" rgba="0 1 0 0" group="4"/>
    </body>
    <!-- corn cob lying along local x (11 cm), box collision (no rolling), pinched across y (3 cm) -->
    <body name="corn" pos="0.2091 -0.1991 -0.08" quat="0.7657 0 0 -0.6432" childclass="object">
      <freejoint name="corn"/>
      <geom name="corn" type="box" size="0.055 0.015 0.016" pos="0 0 0.016" mass="0.06" rgba="0.98 0.8 0.08 1" group="3"/>
      <geom name="corn_cob" class="vis" type="capsule" size="0.016" fromto="-0.039 0 0.016 0.026 0 0.016" rgba="0.98 0.8 0.08 1"/>
      <geom name="corn_husk" class="vis" type="capsule" size="0.0105" fromto="0.03 0 0.016 0.045 0 0.016" rgba="0.3 0.6 0.18 1"/>
      <site name="corn_grasp" pos="-0.008 0 0.027" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
    <!-- sushi (nigiri): white rice block, salmon slab, nori band; 5 x 2.6 x 2.3 cm, pinched across y -->
    <body name="sushi" pos="0.2831 0.0517 -0.08" quat="0.9927 0 0 -0.1204" childclass="object">
      <freejoint name="sushi"/>
      <geom name="sushi" type="box" size="0.022 0.012 0.0085" pos="0 0 0.0085" mass="0.02" rgba="0.97 0.97 0.94 1"/>
      <geom name="sushi_fish" type="box" size="0.025 0.013 0.003" pos="0 0 0.02" mass="0.008" rgba="0.98 0.45 0.28 1"/>
      <geom name="sushi_nori" class="vis" type="box" size="0.005 0.0133 0.0118" pos="0 0 0.0118" rgba="0.08 0.12 0.08 1"/>
      <site name="sushi_grasp" pos="0 0 0.026" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
  </worldbody>
  <contact>
    <exclude body1="cabinet" body2="drawer"/>
  </contact>
</mujoco>
