<!-- FetchPickAndPlace (docs/tasks.md): grasp the block, carry it to a target (half in the air). -->
<mujoco model="FetchPickAndPlace">
  <include file="../common/shared.xml"/>
  <worldbody>
    <geom name="floor0" type="plane" pos="0.8 0.75 0" size="0.85 0.7 1" condim="3"
          material="floor_mat"/>
    <body name="floor0" pos="0.8 0.75 0">
      <site name="target0" pos="0 0 0.5" size="0.02" rgba="1 0 0 1" type="sphere"/>
    </body>
    <include file="../common/mocap.xml"/>
    <!-- Fixed base: the original's base slides (slide0 0.405, slide1 0.48) have damping 1e11. -->
    <body name="robot0:base_mount" pos="0.6919 0.7441 0">
      <include file="../common/robot.xml"/>
    </body>
    <body name="table0" pos="1.3 0.75 0.2">
      <geom name="table0" type="box" size="0.25 0.35 0.2" mass="2000" material="table_mat"/>
    </body>
    <include file="../common/block.xml"/>
    <light name="light0" directional="true" pos="0 0 4" dir="0 0 -1" ambient="0.2 0.2 0.2"
           diffuse="0.8 0.8 0.8" specular="0.3 0.3 0.3" castshadow="false"/>
  </worldbody>
  <!-- Finger position servos, l then r; ctrl = q + a3 is set by the env each step. -->
  <actuator>
    <position name="robot0:l_gripper_finger_joint" joint="robot0:l_gripper_finger_joint"
              kp="30000" ctrllimited="true" ctrlrange="0 0.2" forcelimited="false" user="1"/>
    <position name="robot0:r_gripper_finger_joint" joint="robot0:r_gripper_finger_joint"
              kp="30000" ctrllimited="true" ctrlrange="0 0.2" forcelimited="false" user="1"/>
  </actuator>
</mujoco>
