<!-- The 5 cm, 2 kg block of Push and PickAndPlace. Goes in <worldbody>. -->
<mujoco>
  <body name="object0" pos="0.025 0.025 0.025">
    <joint name="object0:joint" type="free" damping="0.01"/>
    <geom name="object0" type="box" size="0.025 0.025 0.025" condim="3" mass="2"
          material="block_mat"/>
    <site name="object0" pos="0 0 0" size="0.02" rgba="1 0 0 1" type="sphere"/>
  </body>
</mujoco>
