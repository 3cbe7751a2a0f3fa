<!-- Shared model header of every TRA Station scene: compiler, physics, render settings, the
     WidowX 250's defaults and actuators. Included at the top level of each scene file. -->
<mujocoinclude>
  <compiler angle="radian" autolimits="true"/>
  <!-- 500 Hz physics; elliptic cones with a high impratio keep grasps from slipping -->
  <option timestep="0.002" cone="elliptic" impratio="10" iterations="50"/>
  <size nconmax="500" njmax="2000"/>
  <visual>
    <!-- software rendering: no MSAA, a small shadow map -->
    <quality offsamples="0" shadowsize="1024"/>
    <global offwidth="640" offheight="480" fovy="45"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.3 0.3 0.3" specular="0.05 0.05 0.05"/>
    <map znear="0.01" zfar="20"/>
  </visual>

  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.26 0.27 0.29" rgb2="0.22 0.23 0.25" width="256" height="256"/>
    <material name="floor" texture="floor_tex" texrepeat="8 8"/>
    <texture name="wood_tex" type="2d" builtin="flat" rgb1="0.74 0.62 0.47" width="16" height="16"/>
    <material name="table" texture="wood_tex" specular="0.1"/>
    <material name="arm_black" rgba="0.12 0.12 0.13 1" specular="0.3"/>
    <material name="arm_grey" rgba="0.45 0.46 0.48 1" specular="0.3"/>
    <material name="finger" rgba="0.2 0.2 0.22 1"/>
  </asset>

  <default>
    <default class="arm">
      <joint damping="3" armature="0.05"/>
      <geom material="arm_black" contype="1" conaffinity="1" condim="3"/>
      <position kp="50" forcerange="-35 35"/>
    </default>
    <default class="finger">
      <joint type="slide" damping="2" armature="0.01" range="0.015 0.037"/>
      <geom type="box" material="finger" condim="4" friction="1.5 0.02 0.002" solref="0.005 1" solimp="0.95 0.99 0.001"/>
      <position kp="200" forcerange="-10 10" ctrlrange="0.005 0.037"/>
    </default>
    <default class="object">
      <geom condim="4" friction="1.0 0.01 0.001" solref="0.005 1" solimp="0.95 0.99 0.001"/>
      <joint damping="0.0005"/>
    </default>
    <default class="fixture">
      <geom condim="3" friction="0.8 0.005 0.0001"/>
    </default>
  </default>

  <contact>
    <exclude body1="left_finger_link" body2="right_finger_link"/>
  </contact>

  <actuator>
    <position class="arm" name="waist" joint="waist" ctrlrange="-3.14158 3.14158"/>
    <position class="arm" name="shoulder" joint="shoulder" ctrlrange="-1.88496 1.98968"/>
    <position class="arm" name="elbow" joint="elbow" ctrlrange="-2.14675 1.6057"/>
    <position class="arm" name="forearm_roll" joint="forearm_roll" ctrlrange="-3.14158 3.14158"/>
    <position class="arm" name="wrist_angle" joint="wrist_angle" ctrlrange="-1.74533 2.14675"/>
    <position class="arm" name="wrist_rotate" joint="wrist_rotate" ctrlrange="-3.14158 3.14158"/>
    <position class="finger" name="left_finger" joint="left_finger"/>
    <position class="finger" name="right_finger" joint="right_finger"/>
  </actuator>
</mujocoinclude>
