<mujoco model="semantic_generalization">
  <include file="common/base.xml"/>
  <!-- scene-local: purely visual geoms (no contacts, no mass) -->
  <default>
    <default class="vis">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
  </default>
  <worldbody>
    <include file="common/tabletop.xml"/>
    <!-- bowl: blue, floor 9.4 cm, walls flaring from 12 cm to 15 cm across, 5 cm tall. bowl_region is
         the inside: a cylinder from the floor's top (z 0.006) to the rim (z 0.050), 7 cm in radius -->
    <body name="bowl" pos="0.301 -0.0298 -0.08" childclass="object">
      <freejoint name="bowl"/>
      <geom name="bowl_col0" type="box" size="0.0472 0.0472 0.003" pos="0 0 0.003" mass="0.05625" rgba="0.1 0.35 0.9 1"/>
      <geom name="bowl_col1" type="box" size="0.0472 0.0472 0.003" pos="0 0 0.003" mass="0.05625" rgba="0.1 0.35 0.9 1" quat="0.9239 0 0 0.3827"/>
      <geom name="bowl_wall0" type="box" size="0.003 0.0144 0.0239" pos="0.0708 0 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="0.9854 0 0.17 0"/>
      <geom name="bowl_wall1" type="box" size="0.003 0.0144 0.0239" pos="0.0654 0.0271 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="0.9665 -0.0332 0.1667 0.1923"/>
      <geom name="bowl_wall2" type="box" size="0.003 0.0144 0.0239" pos="0.0501 0.0501 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="0.9104 -0.065 0.157 0.3771"/>
      <geom name="bowl_wall3" type="box" size="0.003 0.0144 0.0239" pos="0.0271 0.0654 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="0.8194 -0.0944 0.1413 0.5475"/>
      <geom name="bowl_wall4" type="box" size="0.003 0.0144 0.0239" pos="0 0.0708 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="0.6968 -0.1202 0.1202 0.6968"/>
      <geom name="bowl_wall5" type="box" size="0.003 0.0144 0.0239" pos="-0.0271 0.0654 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="0.5475 -0.1413 0.0944 0.8194"/>
      <geom name="bowl_wall6" type="box" size="0.003 0.0144 0.0239" pos="-0.0501 0.0501 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="0.3771 -0.157 0.065 0.9104"/>
      <geom name="bowl_wall7" type="box" size="0.003 0.0144 0.0239" pos="-0.0654 0.0271 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="0.1923 -0.1667 0.0332 0.9665"/>
      <geom name="bowl_wall8" type="box" size="0.003 0.0144 0.0239" pos="-0.0708 0 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="0 -0.17 0 0.9854"/>
      <geom name="bowl_wall9" type="box" size="0.003 0.0144 0.0239" pos="-0.0654 -0.0271 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="-0.1923 -0.1667 -0.0332 0.9665"/>
      <geom name="bowl_wall10" type="box" size="0.003 0.0144 0.0239" pos="-0.0501 -0.0501 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="-0.3771 -0.157 -0.065 0.9104"/>
      <geom name="bowl_wall11" type="box" size="0.003 0.0144 0.0239" pos="-0.0271 -0.0654 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="-0.5475 -0.1413 -0.0944 0.8194"/>
      <geom name="bowl_wall12" type="box" size="0.003 0.0144 0.0239" pos="-0 -0.0708 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="-0.6968 -0.1202 -0.1202 0.6968"/>
      <geom name="bowl_wall13" type="box" size="0.003 0.0144 0.0239" pos="0.0271 -0.0654 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="-0.8194 -0.0944 -0.1413 0.5475"/>
      <geom name="bowl_wall14" type="box" size="0.003 0.0144 0.0239" pos="0.0501 -0.0501 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="-0.9104 -0.065 -0.157 0.3771"/>
      <geom name="bowl_wall15" type="box" size="0.003 0.0144 0.0239" pos="0.0654 -0.0271 0.0275" mass="0.0086" rgba="0.1 0.35 0.9 1" quat="-0.9665 -0.0332 -0.1667 0.1923"/>
      <site name="bowl_region" type="cylinder" size="0.070 0.022" pos="0 0 0.028" rgba="0 1 0 0" group="4"/>
    </body>
    <!-- plate: 16 cm (room for the corn and the sushi side by side), white with a coloured rim,
         8 mm thick; octagon box collision. plate_region
         stands on its top face (z 0.008): what rests there is on the plate -->
    <body name="plate" pos="0.4157 0.2276 -0.08" childclass="object">
      <freejoint name="plate"/>
      <geom name="plate_col0" type="box" size="0.072 0.072 0.004" pos="0 0 0.004" mass="0.15" rgba="0.96 0.96 0.93 1" group="3"/>
      <geom name="plate_col1" type="box" size="0.072 0.072 0.004" pos="0 0 0.004" mass="0.15" rgba="0.96 0.96 0.93 1" quat="0.9239 0 0 0.3827" group="3"/>
      <geom name="plate" class="vis" type="cylinder" size="0.078 0.0036" pos="0 0 0.0036" rgba="0.95 0.8 0.3 1"/>
      <geom name="plate_top" class="vis" type="cylinder" size="0.064 0.004" pos="0 0 0.0043" rgba="0.96 0.96 0.93 1"/>
      <site name="plate_region" type="cylinder" size="0.068 0.015" pos="0 0 0.023" rgba="0 1 0 0" group="4"/>
    </body>
    <!-- banana: curved arc of 3 capsules in the xy plane (13 cm), brown tips; pinched at the middle across y (3.2 cm) -->
    <body name="banana" pos="0.2302 0.2138 -0.08" quat="0.9866 0 0 -0.1629" childclass="object">
      <freejoint name="banana"/>
      <geom name="banana" type="capsule" size="0.016" fromto="-0.022 -0.008 0.016 0.022 -0.008 0.016" mass="0.03" rgba="0.98 0.9 0.45 1"/>
      <geom name="banana_end0" type="capsule" size="0.014400000000000001" fromto="0.022 -0.008 0.016 0.0501 0.0073 0.016" mass="0.015" rgba="0.98 0.9 0.45 1"/>
      <geom name="banana_end1" type="capsule" size="0.014400000000000001" fromto="-0.022 -0.008 0.016 -0.0501 0.0073 0.016" mass="0.015" rgba="0.98 0.9 0.45 1"/>
      <geom name="banana_tip0" class="vis" type="capsule" size="0.0065" fromto="0.0501 0.0073 0.016 0.0572 0.0128 0.016" rgba="0.35 0.24 0.08 1"/>
      <geom name="banana_tip1" class="vis" type="capsule" size="0.0065" fromto="-0.0501 0.0073 0.016 -0.0572 0.0128 0.016" rgba="0.35 0.24 0.08 1"/>
      <site name="banana_grasp" pos="0 -0.008 0.027" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
    <!-- corn cob lying along local x (11 cm), box collision (no rolling), pinched across y (3 cm) -->
    <body name="corn" pos="0.1619 0.0456 -0.08" quat="1 0 0 0.0028" childclass="object">
      <freejoint name="corn"/>
      <geom name="corn" type="box" size="0.055 0.015 0.016" pos="0 0 0.016" mass="0.06" rgba="0.98 0.8 0.08 1" group="3"/>
      <geom name="corn_cob" class="vis" type="capsule" size="0.016" fromto="-0.039 0 0.016 0.026 0 0.016" rgba="0.98 0.8 0.08 1"/>
      <geom name="corn_husk" class="vis" type="capsule" size="0.0105" fromto="0.03 0 0.016 0.045 0 0.016" rgba="0.3 0.6 0.18 1"/>
      <site name="corn_grasp" pos="-0.008 0 0.027" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
    <!-- sushi (nigiri): white rice block, salmon slab, nori band; 5 x 2.6 x 2.3 cm, pinched across y -->
    <body name="sushi" pos="0.238 0.1062 -0.08" quat="0.4568 0 0 0.8896" childclass="object">
      <freejoint name="sushi"/>
      <geom name="sushi" type="box" size="0.022 0.012 0.0085" pos="0 0 0.0085" mass="0.02" rgba="0.97 0.97 0.94 1"/>
      <geom name="sushi_fish" type="box" size="0.025 0.013 0.003" pos="0 0 0.02" mass="0.008" rgba="0.98 0.45 0.28 1"/>
      <geom name="sushi_nori" class="vis" type="box" size="0.005 0.0133 0.0118" pos="0 0 0.0118" rgba="0.08 0.12 0.08 1"/>
      <site name="sushi_grasp" pos="0 0 0.026" size="0.005" rgba="1 0 1 0.6" group="4"/>
    </body>
    <!-- mushroom: beige stem + brown cap, 4.1 cm tall, pinched across the 3.3 cm cap -->
    <body name="mushroom" pos="0.3086 0.1668 -0.08" quat="0.3191 0 0 0.9477" childclass="object">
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
</mujoco>
