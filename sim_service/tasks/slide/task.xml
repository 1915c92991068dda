<!-- FetchSlide (docs/tasks.md): strike the low-friction puck so that it slides to the target. -->
<mujoco model="FetchSlide">
  <include file="../common/shared.xml"/>
  <worldbody>
    <geom name="floor0" type="plane" pos="1 0.75 0" size="1.05 0.7 1" condim="3"
          material="floor_mat"/>
    <body name="floor0" pos="1 0.75 0">
      <site name="target0" pos="0 0 0.5" size="0.02" rgba="1 0 0 1" type="sphere"/>
    </body>
    <include file="../common/mocap.xml"/>
    <!-- Fixed base: the original's base slides (slide0 0.05, slide1 0.48) have damping 1e11. -->
    <body name="robot0:base_mount" pos="0.3369 0.7441 0">
      <include file="../common/robot.xml"/>
    </body>
    <body name="table0" pos="1.32441906 0.75018422 0.2">
      <geom name="table0" type="box" size="0.625 0.45 0.2" mass="2000"
            friction="0.1 0.005 0.0001" material="table_mat"/>
    </body>
    <body name="object0" pos="0.025 0.025 0.02">
      <joint name="object0:joint" type="free" damping="0.01"/>
      <geom name="object0" type="cylinder" size="0.025 0.02" condim="3" mass="2"
            friction="0.1 0.005 0.0001" material="puck_mat"/>
      <site name="object0" pos="0 0 0" size="0.02" rgba="1 0 0 1" type="sphere"/>
    </body>
    <light name="light0" directional="true" pos="0 0 4" dir="0 0 -1" ambient="0.2 0.2 0.2"
           diffuse="0.8 0.8 0.8" specular="0.3 0.3 0.3" castshadow="false"/>
  </worldbody>
</mujoco>
