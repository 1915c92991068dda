<!-- Options, assets, defaults and constraints shared by the four Fetch tasks (docs/tasks.md).
     Include paths resolve relative to the main model file (tasks/<task>/task.xml). -->
<mujoco>
  <compiler angle="radian"/>
  <option timestep="0.002">
    <flag warmstart="enable"/>
  </option>
  <!-- Free camera of the viewer: distance 2.5 = 1.5 x extent. -->
  <visual>
    <global azimuth="132" elevation="-14" offwidth="480" offheight="480"/>
    <quality shadowsize="0"/>
  </visual>
  <statistic center="1.3 0.75 0.55" extent="1.6667"/>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.44 0.85 0.56"
             rgb2="0.46 0.87 0.58" width="32" height="32"/>
    <material name="floor_mat" rgba="0.2 0.2 0.2 1" specular="0" shininess="0.5"/>
    <material name="table_mat" rgba="0.93 0.93 0.93 1" specular="0" shininess="0.5"/>
    <material name="block_mat" rgba="0.2 0.2 0.2 1" specular="0" shininess="0.5"/>
    <material name="puck_mat" rgba="0.2 0.2 0.2 1" specular="0" shininess="0.5"/>
    <material name="robot0:grey_mat" rgba="0.356 0.361 0.376 1" specular="0.4" shininess="0.03"/>
    <material name="robot0:blue_mat" rgba="0.086 0.506 0.767 1" specular="0.4" shininess="0.03"/>
    <material name="robot0:white_mat" rgba="1 1 1 1" specular="0.4" shininess="0.03"/>
    <material name="robot0:estop_mat" rgba="0.8 0 0 1" specular="0.4" shininess="0.03"/>
  </asset>

  <!-- Robot defaults. Robot geoms have contype 0: they never touch each other, only world geoms
       (table, floor, object) with conaffinity 1. -->
  <default>
    <default class="robot0:fetch">
      <geom margin="0.001" solimp="0.99 0.99 0.01" solref="0.01 1" contype="0" conaffinity="1"
            material="robot0:white_mat"/>
      <joint type="hinge" armature="1" damping="50" frictionloss="0" stiffness="0"/>
      <!-- Upper arm and head: visual only, far from anything they could hit. -->
      <default class="robot0:visual">
        <geom conaffinity="0" group="1"/>
      </default>
      <default class="robot0:fetchGripper">
        <geom type="box" condim="4" friction="1 0.05 0.01" material="robot0:grey_mat"/>
        <joint type="slide" armature="100" damping="1000" limited="true" range="0 0.05"
               solreflimit="0.01 1" solimplimit="0.99 0.999 0.01"/>
      </default>
    </default>
  </default>

  <!-- Mocap weld, identity relative pose: the gripper sits exactly at the mocap body. -->
  <equality>
    <weld body1="robot0:mocap" body2="robot0:gripper_link" relpose="0 0 0 1 0 0 0"
          solref="0.02 1" solimp="0.9 0.95 0.001"/>
  </equality>
  <contact>
    <exclude body1="robot0:r_gripper_finger_link" body2="robot0:l_gripper_finger_link"/>
    <exclude body1="robot0:torso_lift_link" body2="robot0:torso_fixed_link"/>
    <exclude body1="robot0:torso_lift_link" body2="robot0:shoulder_pan_link"/>
  </contact>
</mujoco>
