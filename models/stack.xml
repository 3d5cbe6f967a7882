<!--
  robosuite's Stack, rebuilt for mjteleop: the Lift table and Panda with two cubes, red cube A
  (half-size 0.02) to be placed on green cube B (half-size 0.025). Positions and yaws are drawn
  per episode by mjteleop.tasks.stack; the values here are the nominal ones.
-->
<mujoco model="stack">
  <asset>
    <model name="panda" file="panda.xml"/>
  </asset>
  <include file="scene_common.xml"/>

  <worldbody>
    <body name="cubeA_main" pos="0 -0.06 0.82">
      <freejoint name="cubeA_joint0"/>
      <geom name="cubeA_g0" class="object" size="0.02 0.02 0.02"/>
      <geom name="cubeA_g0_vis" class="object_visual" size="0.02 0.02 0.02" material="cube_red"/>
    </body>
    <body name="cubeB_main" pos="0 0.06 0.825">
      <freejoint name="cubeB_joint0"/>
      <geom name="cubeB_g0" class="object" size="0.025 0.025 0.025"/>
      <geom name="cubeB_g0_vis" class="object_visual" size="0.025 0.025 0.025" material="cube_green"/>
    </body>
  </worldbody>
</mujoco>
