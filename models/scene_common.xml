<!--
  What Lift and Stack share: physics options, floor, lights, the table, the robot's pedestal and
  the mount where the Panda is attached with the prefix "robot0_" (each scene declares
  the <model> asset itself: MuJoCo resolves a <model> file inside an include wrongly), and robosuite's cameras.
  The arm brings its gripper and its home keyframe (robot0_home); mjteleop.sim.bundled renames
  the gripper's nested names robot0_gripper0_right_* to robosuite's gripper0_right_*.
-->
<mujoco>
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual>
    <!-- Sized for CPU (Mesa) rendering as well as GPUs: a 2048 shadow map draws about twice as fast
         as 4096 in software, and the offscreen buffer fits the 640x480 videos and camera images.
         The headlight is MuJoCo's default and the near clip robosuite's, as in robosuite's renders. -->
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
    <map znear="0.001"/>
  </visual>

  <default>
    <!-- As in robosuite: collision geoms in group 0 (transparent here), what is seen in group 1. -->
    <default class="object">
      <geom type="box" condim="4" friction="1 0.005 0.0001" density="1000" solref="0.01 1" group="0" rgba="0.5 0.5 0.5 0"/>
    </default>
    <default class="object_visual">
      <geom type="box" contype="0" conaffinity="0" density="0" group="1"/>
    </default>
    <default class="scene_visual">
      <geom contype="0" conaffinity="0" density="0" group="1"/>
    </default>
  </default>

  <!-- robosuite's table arena (arenas/table_arena.xml) drawn with MuJoCo's builtin textures only: the
       same gradient sky, walls, table and light; each image texture of robosuite's is replaced by a
       flat colour (or a tiling) of its mean colour, so the scene needs no image file. -->
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.9 0.9 1" rgb2="0.2 0.3 0.4" width="64" height="64"/>
    <!-- robosuite's light-gray-floor-tile.png is sRGB: its mean colour as MuJoCo shows it -->
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.63 0.565 0.5" rgb2="0.61 0.545 0.48"
             mark="edge" markrgb="0.5 0.45 0.4" width="64" height="64"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="2 2" texuniform="true" specular="0" shininess="0" reflectance="0.01"/>
    <!-- flat textures rather than rgba: MuJoCo lights a textured material (specular too) as robosuite's -->
    <texture name="walls_tex" type="2d" builtin="flat" rgb1="0.873 0.857 0.831" width="16" height="16"/>
    <material name="walls_mat" texture="walls_tex" texrepeat="3 3" texuniform="true" specular="0.1" shininess="0.1"/>
    <texture name="table_tex" type="cube" builtin="flat" rgb1="0.975 0.973 0.955" width="16" height="16"/>
    <material name="table_mat" texture="table_tex" specular="0.2" shininess="0"/>
    <texture name="leg_tex" type="cube" builtin="flat" rgb1="0.714 0.714 0.714" width="16" height="16"/>
    <material name="leg_mat" texture="leg_tex" shininess="0.8" reflectance="0.8"/>
    <material name="mount_mat" rgba="0.2 0.2 0.2 1"/>
    <texture name="cube_red_tex" type="cube" builtin="flat" rgb1="0.721 0.235 0.279" width="16" height="16"/>
    <material name="cube_red" texture="cube_red_tex" specular="0.4" shininess="0.1"/>
    <texture name="cube_green_tex" type="cube" builtin="flat" rgb1="0.347 0.566 0.365" width="16" height="16"/>
    <material name="cube_green" texture="cube_green_tex" specular="0.4" shininess="0.1"/>
  </asset>

  <worldbody>
    <light name="light" pos="1 1 1.5" dir="-0.2 -0.2 -1" specular="0.3 0.3 0.3" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.125" material="floor_mat" group="1"/>
    <geom name="wall_leftcorner_visual" class="scene_visual" type="box" size="1.06 1.5 0.01" pos="-1.25 2.25 1.5"
          quat="0.6532815 0.6532815 0.2705981 0.2705981" material="walls_mat"/>
    <geom name="wall_rightcorner_visual" class="scene_visual" type="box" size="1.06 1.5 0.01" pos="-1.25 -2.25 1.5"
          quat="0.6532815 0.6532815 -0.2705981 -0.2705981" material="walls_mat"/>
    <geom name="wall_left_visual" class="scene_visual" type="box" size="1.75 1.5 0.01" pos="1.25 3 1.5"
          quat="0.7071 0.7071 0 0" material="walls_mat"/>
    <geom name="wall_right_visual" class="scene_visual" type="box" size="1.75 1.5 0.01" pos="1.25 -3 1.5"
          quat="0.7071 -0.7071 0 0" material="walls_mat"/>
    <geom name="wall_rear_visual" class="scene_visual" type="box" size="1.5 1.5 0.01" pos="-2 0 1.5"
          quat="0.5 0.5 0.5 0.5" material="walls_mat"/>
    <geom name="wall_front_visual" class="scene_visual" type="box" size="3 1.5 0.01" pos="3 0 1.5"
          quat="0.5 0.5 -0.5 -0.5" material="walls_mat"/>

    <body name="table" pos="0 0 0.8">
      <geom name="table_collision" type="box" size="0.4 0.4 0.025" pos="0 0 -0.025"
            friction="1 0.005 0.0001" group="0" rgba="0.5 0.5 0.5 0"/>
      <geom name="table_visual" class="scene_visual" type="box" size="0.4 0.4 0.025" pos="0 0 -0.025" material="table_mat"/>
      <!-- robosuite's legs: 0.3 m from the centre, from the floor to the table top's underside -->
      <geom name="table_leg1_visual" type="cylinder" size="0.025 0.3875" pos="0.3 0.3 -0.4125" class="scene_visual" material="leg_mat"/>
      <geom name="table_leg2_visual" type="cylinder" size="0.025 0.3875" pos="-0.3 0.3 -0.4125" class="scene_visual" material="leg_mat"/>
      <geom name="table_leg3_visual" type="cylinder" size="0.025 0.3875" pos="-0.3 -0.3 -0.4125" class="scene_visual" material="leg_mat"/>
      <geom name="table_leg4_visual" type="cylinder" size="0.025 0.3875" pos="0.3 -0.3 -0.4125" class="scene_visual" material="leg_mat"/>
      <site name="table_top" pos="0 0 0" size="0.001" rgba="0 0 0 0"/>
    </body>

    <!-- robosuite's Rethink mount under the arm, in boxes and cylinders: feet, column, top plate -->
    <geom name="fixed_mount0_pedestal_vis" class="scene_visual" type="cylinder" size="0.18 0.285" pos="-0.58 0 0.635"
          material="mount_mat"/>
    <geom name="mount_feet_visual" class="scene_visual" type="box" size="0.375 0.34 0.175" pos="-0.685 0 0.175" material="mount_mat"/>
    <geom name="mount_top_visual" class="scene_visual" type="cylinder" size="0.125 0.01" pos="-0.565 0 0.912" material="mount_mat"/>
    <body name="robot0_base" pos="-0.56 0 0.912">
      <camera name="robot0_robotview" pos="1 0 0.4" quat="0.653 0.271 0.271 0.653"/>
      <attach model="panda" body="link0" prefix="robot0_"/>
    </body>

    <!-- robosuite 1.5.2's cameras as its table arena and Panda write them (quat as written, fovy 45) -->
    <camera name="frontview" pos="1.6 0 1.45" quat="0.56 0.43 0.43 0.56"/>
    <camera name="birdview" pos="-0.2 0 3.0" quat="0.7071 0 0 0.7071"/>
    <camera name="agentview" pos="0.5 0 1.35" quat="0.653 0.271 0.271 0.653"/>
    <!-- robosuite's sideview at (-0.05651774593317116, 1.2761224129427358, 1.4879572214102434): in a frame, so
         the 6 significant digits of MuJoCo's XML writer keep it to 1e-8 in every recorded model_file -->
    <frame pos="-0.05 1.27 1.48">
      <camera name="sideview" pos="-0.00651774593317116 0.0061224129427358 0.0079572214102434"
              quat="0.009905065491771751 0.006877963156909582 0.5912228352893879 0.806418094001364"/>
    </frame>
  </worldbody>
</mujoco>
