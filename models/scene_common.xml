<!--
  What Lift and Stack share: physics options, floor, lights, the table, the robot's pedestal and
  the mount where the Panda is attached with the prefix "robot0_" (each scene declares
  the <model> asset itself: MuJoCo resolves a <model> file inside an include wrongly), and robosuite's four cameras.
  The arm brings its gripper and its home keyframe (robot0_home); mjteleop.sim.bundled renames
  the gripper's nested names robot0_gripper0_right_* to robosuite's gripper0_right_*.
-->
<mujoco>
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual>
    <!-- Sized for CPU (Mesa) rendering as well as GPUs: a 2048 shadow map draws about twice as fast
         as 4096 in software, and the offscreen buffer fits the 640x480 videos and camera images. -->
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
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
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
  </default>

  <asset>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.22 0.24 0.27" rgb2="0.17 0.19 0.22" width="512" height="512"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="8 8" reflectance="0.05"/>
    <texture name="table_tex" type="2d" builtin="flat" rgb1="0.55 0.42 0.3" width="64" height="64"/>
    <material name="table_mat" texture="table_tex" specular="0.2" shininess="0.2"/>
    <material name="leg_mat" rgba="0.3 0.3 0.32 1" specular="0.4"/>
    <material name="cube_red" rgba="0.85 0.1 0.1 1" specular="0.3"/>
    <material name="cube_green" rgba="0.1 0.7 0.2 1" specular="0.3"/>
  </asset>

  <worldbody>
    <light name="key" pos="1 1 3.5" dir="-0.3 -0.3 -1" directional="true" castshadow="true" diffuse="0.6 0.6 0.6"/>
    <light name="fill" pos="-2 -1 3" dir="0.5 0.3 -1" directional="true" castshadow="false" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="floor_mat" group="1"/>

    <body name="table" pos="0 0 0.8">
      <geom name="table_collision" type="box" size="0.4 0.4 0.025" pos="0 0 -0.025"
            friction="1 0.005 0.0001" group="0" rgba="0.5 0.5 0.5 0"/>
      <geom name="table_visual" class="scene_visual" type="box" size="0.4 0.4 0.025" pos="0 0 -0.025" material="table_mat"/>
      <geom name="table_leg1" type="cylinder" size="0.025 0.3875" pos="0.35 0.35 -0.4375" class="scene_visual" material="leg_mat"/>
      <geom name="table_leg2" type="cylinder" size="0.025 0.3875" pos="-0.35 0.35 -0.4375" class="scene_visual" material="leg_mat"/>
      <geom name="table_leg3" type="cylinder" size="0.025 0.3875" pos="0.35 -0.35 -0.4375" class="scene_visual" material="leg_mat"/>
      <geom name="table_leg4" type="cylinder" size="0.025 0.3875" pos="-0.35 -0.35 -0.4375" class="scene_visual" material="leg_mat"/>
      <site name="table_top" pos="0 0 0" size="0.001" rgba="0 0 0 0"/>
    </body>

    <geom name="fixed_mount0_pedestal_vis" class="scene_visual" type="cylinder" size="0.1 0.456" pos="-0.6 0 0.456"
          material="leg_mat"/>
    <body name="robot0_base" pos="-0.56 0 0.912">
      <attach model="panda" body="link0" prefix="robot0_"/>
    </body>

    <camera name="frontview" pos="1.6 0 1.45" xyaxes="0 1 0 -0.5 0 0.866" fovy="45"/>
    <camera name="agentview" pos="0.5 0 1.35" xyaxes="0 1 0 -0.707 0 0.707" fovy="45"/>
    <camera name="birdview" pos="-0.2 0 3.0" xyaxes="0 1 0 -1 0 0" fovy="45"/>
    <camera name="sideview" pos="-0.05651774593317116 1.2761224129427358 1.4879572214102434"
            xyaxes="-1 0 0 0 -0.5 0.866" fovy="45"/>
  </worldbody>
</mujoco>
