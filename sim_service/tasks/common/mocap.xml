<!-- The mocap body the gripper is welded to; visual only. Goes in <worldbody>. -->
<mujoco>
  <body name="robot0:mocap" pos="0 0 0" mocap="true">
    <geom type="box" size="0.005 0.005 0.005" rgba="0 0.5 0 0.7" contype="0" conaffinity="0"
          group="1"/>
  </body>
</mujoco>
