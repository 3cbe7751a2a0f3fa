<!-- The room, the table and the WidowX 250 on its pedestal. Included inside <worldbody>.
     World frame = the arm's base frame: x forward, y to the arm's left, z up; the table top
     is at z = -0.08 m. -->
<mujocoinclude>
  <light name="key" pos="0.1 -0.3 1.2" dir="0.1 0.25 -1" diffuse="0.45 0.45 0.45" castshadow="true"/>
  <light name="fill" pos="0.6 0.6 1.0" dir="-0.3 -0.4 -1" diffuse="0.15 0.15 0.15" castshadow="false"/>
  <geom name="floor" type="plane" pos="0 0 -0.8" size="3 3 0.05" material="floor" contype="0" conaffinity="0"/>
  <geom name="table" class="fixture" type="box" pos="0.25 0.05 -0.1" size="0.37 0.42 0.02" material="table"/>
  <geom name="table_leg" type="box" pos="0.25 0.05 -0.45" size="0.05 0.05 0.33" rgba="0.3 0.3 0.3 1" contype="0" conaffinity="0"/>
  <geom name="pedestal" class="fixture" type="box" pos="-0.02 0 -0.04" size="0.07 0.07 0.04" rgba="0.2 0.2 0.22 1"/>

  <!-- Bridge-like fixed camera behind and above the arm's right shoulder -->
  <body name="camera_target" pos="0.30 0.05 -0.08"/>
  <camera name="over_shoulder" pos="0.0 -0.62 0.58" mode="targetbody" target="camera_target" fovy="55"/>

  <body name="base_link" pos="0 0 0" childclass="arm">
    <geom name="base" type="box" pos="0 0 0.02" size="0.05 0.05 0.02" material="arm_grey" mass="0.8"/>
    <geom name="base_turret" type="cylinder" pos="0 0 0.05" size="0.035 0.012" mass="0.1"/>
    <body name="shoulder_link" pos="0 0 0.072">
      <joint name="waist" axis="0 0 1" range="-3.14158 3.14158"/>
      <geom name="shoulder" type="cylinder" pos="0 0 0.018" size="0.03 0.018" mass="0.3"/>
      <body name="upper_arm_link" pos="0 0 0.03865">
        <joint name="shoulder" axis="0 1 0" range="-1.88496 1.98968"/>
        <geom name="upper_arm" type="capsule" fromto="0 0 0 0.04975 0 0.25" size="0.022" mass="0.25"/>
        <body name="upper_forearm_link" pos="0.04975 0 0.25">
          <joint name="elbow" axis="0 1 0" range="-2.14675 1.6057"/>
          <geom name="upper_forearm" type="capsule" fromto="0 0 0 0.175 0 0" size="0.02" mass="0.2"/>
          <body name="lower_forearm_link" pos="0.175 0 0">
            <joint name="forearm_roll" axis="1 0 0" range="-3.14158 3.14158"/>
            <geom name="lower_forearm" type="capsule" fromto="0.01 0 0 0.075 0 0" size="0.018" material="arm_grey" mass="0.12"/>
            <body name="wrist_link" pos="0.075 0 0">
              <joint name="wrist_angle" axis="0 1 0" range="-1.74533 2.14675"/>
              <geom name="wrist" type="capsule" fromto="0 0 0 0.045 0 0" size="0.017" mass="0.08"/>
              <body name="gripper_link" pos="0.065 0 0">
                <joint name="wrist_rotate" axis="1 0 0" range="-3.14158 3.14158"/>
                <geom name="palm" type="box" pos="0.03 0 0" size="0.012 0.036 0.016" material="arm_grey" mass="0.08"/>
                <geom name="gripper_bar" type="box" pos="0.01 0 0" size="0.012 0.018 0.018" mass="0.04"/>
                <camera name="wrist" pos="0.02 0 0.05" xyaxes="0 -1 0 0.6 0 0.8" fovy="75"/>
                <!-- the end-effector frame: z up (against the approach), x forward when pointing down -->
                <site name="ee" pos="0.088 0 0" euler="0 -1.5707963 0" size="0.006" rgba="1 0.2 0.2 0.6" group="4"/>
                <body name="left_finger_link" pos="0.066 0 0">
                  <joint name="left_finger" class="finger" axis="0 1 0"/>
                  <geom name="left_pad" class="finger" pos="0.022 -0.006 0" size="0.024 0.004 0.012" mass="0.02"/>
                </body>
                <body name="right_finger_link" pos="0.066 0 0">
                  <joint name="right_finger" class="finger" axis="0 -1 0"/>
                  <geom name="right_pad" class="finger" pos="0.022 0.006 0" size="0.024 0.004 0.012" mass="0.02"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </body>
</mujocoinclude>
