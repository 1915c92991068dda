<!-- FetchReach (docs/tasks.md): move the grip site to the red target. No object, no actuators. -->
<mujoco model="FetchReach">
  <include file="../common/shared.xml"/>
  <worldbody>
    <geom name="floor0" type="plane" pos="0.8 0.75 0" size="0.85 0.7 1" condim="3"
          material="floor_mat"/>
    <body name="floor0" pos="0.8 0.75 0">
      <site name="target0" pos="0 0 0.5" size="0.02" rgba="1 0 0 1" type="sphere"/>
    </body>
    <include file="../common/mocap.xml"/>
    <!-- Fixed base: the original's base slides (slide0 0.4049, slide1 0.48) have damping 1e11. -->
    <body name="robot0:base_mount" pos="0.6918 0.7441 0">
      <include file="../common/robot.xml"/>
    </body>
    <body name="table0" pos="1.3 0.75 0.2">
      <geom name="table0" type="box" size="0.25 0.35 0.2" mass="2000" material="table_mat"/>
    </body>
    <light name="light0" directional="true" pos="0 0 4" dir="0 0 -1" ambient="0.2 0.2 0.2"
           diffuse="0.8 0.8 0.8" specular="0.3 0.3 0.3" castshadow="false"/>
  </worldbody>
</mujoco>
