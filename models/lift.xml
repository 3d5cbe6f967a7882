<!--
  robosuite's Lift, rebuilt for mjteleop: a 0.8 x 0.8 m table with its top at z = 0.8, the Panda
  mounted at (-0.56, 0, 0.912), one cube. The cube's size, position and yaw are drawn per episode
  by mjteleop.tasks.lift; the values here are the nominal ones.
-->
<mujoco model="lift">
  <asset>
    <model name="panda" file="panda.xml"/>
  </asset>
  <include file="scene_common.xml"/>

  <worldbody>
    <body name="cube_main" pos="0 0 0.821">
      <freejoint name="cube_joint0"/>
      <!-- Fixed inertia (a 42 mm cube at 1000 kg/m^3), so drawing a new size per episode leaves the
           dynamics model unchanged apart from the box itself. -->
      <inertial pos="0 0 0" mass="0.0741" diaginertia="2.18e-05 2.18e-05 2.18e-05"/>
      <geom name="cube_g0" class="object" size="0.021 0.021 0.021"/>
      <geom name="cube_g0_vis" class="object_visual" size="0.021 0.021 0.021" material="cube_red"/>
    </body>
  </worldbody>
</mujoco>
