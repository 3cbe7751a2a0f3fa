<mujoco model="drawer">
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
    <body name="mushroom" pos="0.1875 0.0225 -0.08" quat="0.6759 0 0 0.737" childclass="object">
      <freejoint name="mushroom"/>
      <geom name="mushroom_stem_col0" type="box" size="0.0115 0.0115 0.012" pos="0 0 0.012" mass="0.007" rgba="0.93 0.84 0.66 1" group="3"/>
      <geom name="mushroom_stem_col1" type="box" size="0.0115 0.0115 0.012" pos="0 0 0.012" mass="0.007" rgba="0.93 0.84 0.66 1" quat="0.9239 0 0 0.3827" group="3"/>
      <geom name="mushroom_cap_col0" type="box" size="0.0165 0.0165 0.008" pos="0 0 0.031" mass="0.006" rgba="0.5 0.3 0.14 1" group="3"/>
      <geom name="mushroom_cap_col1" type="box" size="0.0165 0.0165 0.008" pos="0 0 0.031" mass="0.006" rgba="0.5 0.3 0.14 1" quat="0.9239 0 0 0.3827" group="3"/>
      <geom name="mushroom_stem" class="vis" type="cylinder" size="0.012 0.013" pos="0 0 0.013" rgba="0.93 0.84 0.66 1"/>
      <geom name="mushroom_cap" class="vis" type="ellipsoid" size="0.018 0.018 0.0115" pos="0 0 0.03" rgba="0.5 0.3 0.14 1"/>
      <site name="mushroom_grasp" pos="0 0 0.03" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
  </worldbody>
  <contact>
    <exclude body1="cabinet" body2="drawer"/>
  </contact>
</mujoco>
