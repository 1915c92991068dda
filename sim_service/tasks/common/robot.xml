<!-- Fetch-like arm of primitive geoms: body offsets, joint axes, ranges and inertials of the
     original Fetch robot.xml, with boxes, capsules and cylinders in place of its meshes; the
     gripper keeps the original's primitives. Included inside the task's robot0:base_mount body,
     which holds the fixed base pose (the original's base slides, damping 1e11, never move).
     Torso and head have no joints: effectively immobile in the original (damping 1e7; the torso
     only creeps 0.00125 up from below its joint limit). See docs/tasks.md. -->
<mujoco>
  <body name="robot0:base_link" childclass="robot0:fetch">
    <inertial pos="-0.0036 0 0.0014" quat="0.7605 -0.0133 -0.0061 0.6491" mass="70.1294"
              diaginertia="1.2869 1.2236 0.9868"/>
    <geom name="robot0:base_link" type="cylinder" size="0.27 0.18" pos="0 0 0.18"
          material="robot0:grey_mat"/>
    <geom name="robot0:estop_link" class="robot0:visual" type="cylinder" size="0.02 0.01"
          pos="-0.1246 0.2389 0.3113" quat="0.7071 0.7071 0 0" material="robot0:estop_mat"/>
    <camera name="external_camera_0" pos="1.3 0 1.2" euler="0 0.75 1.57" fovy="43.3"/>
    <body name="robot0:torso_fixed_link" pos="-0.0869 0 0.3774">
      <inertial pos="-0.0722 0.0057 0.2656" quat="0.9995 0.0249 0.0177 0.011" mass="13.2775"
                diaginertia="0.3865 0.3394 0.1009"/>
      <geom type="box" size="0.068 0.155 0.231" pos="-0.1 0 0.212" material="robot0:grey_mat"/>
    </body>
    <body name="robot0:torso_lift_link" pos="-0.0869 0 0.3774">
      <inertial pos="-0.0013 -0.0009 0.2935" quat="0.9993 -0.0006 0.0336 0.0185"
                mass="10.7796" diaginertia="0.3365 0.3354 0.0943"/>
      <geom type="box" size="0.178 0.171 0.287" pos="-0.007 0 0.316"/>
      <body name="robot0:head_pan_link" pos="0.0531 0 0.603">
        <inertial pos="0.0321 0.0161 0.039" quat="0.5148 0.5451 -0.453 0.4823" mass="2.2556"
                  diaginertia="0.0185 0.0128 0.0095"/>
        <geom class="robot0:visual" type="box" size="0.16 0.143 0.058" pos="0.036 0 0.055"/>
        <body name="robot0:head_tilt_link" pos="0.1425 0 0.058">
          <inertial pos="0.0081 0.0025 0.0113" quat="0.6458 0.66 -0.274 0.2689" mass="0.9087"
                    diaginertia="0.0063 0.0059 0.0014"/>
          <geom class="robot0:visual" type="box" size="0.055 0.105 0.055"
                material="robot0:blue_mat"/>
          <camera name="head_camera_rgb" pos="0.055 0.02 0.0225" quat="0.5 0.5 -0.5 -0.5"
                  fovy="50"/>
        </body>
      </body>
      <body name="robot0:shoulder_pan_link" pos="0.1195 0 0.3486">
        <inertial pos="0.0927 -0.0056 0.0564" quat="-0.1364 0.7624 -0.1562 0.613" mass="2.5587"
                  diaginertia="0.009 0.0086 0.0041"/>
        <joint name="robot0:shoulder_pan_joint" axis="0 0 1" limited="true"
               range="-1.6056 1.6056"/>
        <geom class="robot0:visual" type="capsule" size="0.055" fromto="0 0 0 0.117 0 0.06"/>
        <body name="robot0:shoulder_lift_link" pos="0.117 0 0.06">
          <inertial pos="0.1432 0.0072 -0.0001" quat="0.4382 0.4382 0.555 0.555" mass="2.6615"
                    diaginertia="0.0116 0.0112 0.0023"/>
          <joint name="robot0:shoulder_lift_joint" axis="0 1 0" limited="true"
                 range="-1.221 1.518"/>
          <geom class="robot0:visual" type="capsule" size="0.06" fromto="0 0 0 0.112 0 0"
                material="robot0:blue_mat"/>
          <body name="robot0:upperarm_roll_link" pos="0.219 0 0">
            <inertial pos="0.1165 0.0014 0" quat="-0.0136 0.707 0.0136 0.707" mass="2.3311"
                      diaginertia="0.0047 0.0045 0.0019"/>
            <joint name="robot0:upperarm_roll_joint" axis="1 0 0" limited="false"/>
            <geom class="robot0:visual" type="capsule" size="0.052"
                  fromto="0.004 0 0 0.133 0 0"/>
            <body name="robot0:elbow_flex_link" pos="0.133 0 0">
              <inertial pos="0.1279 0.0073 0" quat="0.4332 0.4332 0.5589 0.5589" mass="2.1299"
                        diaginertia="0.0086 0.0084 0.002"/>
              <joint name="robot0:elbow_flex_joint" axis="0 1 0" limited="true"
                     range="-2.251 2.251"/>
              <geom class="robot0:visual" type="capsule" size="0.052" fromto="0 0 0 0.114 0 0"
                    material="robot0:blue_mat"/>
              <body name="robot0:forearm_roll_link" pos="0.197 0 0">
                <inertial pos="0.1097 -0.0266 0" quat="-0.0715 0.7035 0.0715 0.7035"
                          mass="1.6563" diaginertia="0.0035 0.0031 0.0015"/>
                <joint name="robot0:forearm_roll_joint" axis="1 0 0" limited="false"
                       damping="3.5247" armature="2.7538" stiffness="10"/>
                <geom type="capsule" size="0.052" fromto="0.02 0 0 0.1245 0 0"/>
                <body name="robot0:wrist_flex_link" pos="0.1245 0 0">
                  <inertial pos="0.0882 0.0009 -0.0001" quat="0.4895 0.4895 0.5103 0.5103"
                            mass="1.725" diaginertia="0.0042 0.0042 0.0018"/>
                  <joint name="robot0:wrist_flex_joint" axis="0 1 0" limited="true"
                         range="-2.16 2.16"/>
                  <geom type="capsule" size="0.052" fromto="0 0 0 0.0645 0 0"
                        material="robot0:blue_mat"/>
                  <body name="robot0:wrist_roll_link" pos="0.1385 0 0">
                    <inertial pos="0.0095 0.0004 -0.0002" mass="0.1354"
                              diaginertia="0.0001 0.0001 0.0001"/>
                    <joint name="robot0:wrist_roll_joint" axis="1 0 0" limited="false"/>
                    <geom type="cylinder" size="0.052" fromto="-0.023 0 0 0.019 0 0"/>
                    <body name="robot0:gripper_link" pos="0.1664 0 0">
                      <inertial pos="-0.09 -0.0001 -0.0017" quat="0 0.7071 0 0.7071"
                                mass="1.5175" diaginertia="0.0024 0.0019 0.0013"/>
                      <geom name="robot0:gripper_link" type="box" size="0.061 0.063 0.04"
                            pos="-0.093 0 0" material="robot0:grey_mat"/>
                      <camera name="gripper_camera_rgb" pos="0.055 0.02 0.0225"
                              quat="0.5 0.5 -0.5 -0.5" fovy="50"/>
                      <site name="robot0:grip" pos="0.02 0 0" size="0.02" rgba="1 0 0 0"/>
                      <body name="robot0:r_gripper_finger_link" pos="0 0.0159 0"
                            childclass="robot0:fetchGripper">
                        <inertial pos="-0.01 0 0" mass="4" diaginertia="0.1 0.1 0.1"/>
                        <joint name="robot0:r_gripper_finger_joint" axis="0 1 0" limited="true"
                               range="0 0.05"/>
                        <geom name="robot0:r_gripper_finger_link" pos="0 -0.008 0"
                              size="0.0385 0.007 0.0135"/>
                      </body>
                      <body name="robot0:l_gripper_finger_link" pos="0 -0.0159 0"
                            childclass="robot0:fetchGripper">
                        <inertial pos="-0.01 0 0" mass="4" diaginertia="0.1 0.1 0.1"/>
                        <joint name="robot0:l_gripper_finger_joint" axis="0 -1 0" limited="true"
                               range="0 0.05"/>
                        <geom name="robot0:l_gripper_finger_link" pos="0 0.008 0"
                              size="0.0385 0.007 0.0135"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </body>
</mujoco>
