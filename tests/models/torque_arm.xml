<!--
  A 6-DoF arm driven by torque motors, written for mjteleop's embedding tests: yaw, two pitch
  joints, a wrist roll-pitch-roll and a two-finger gripper driven by one motor
  on their mean opening.
  Nothing compensates gravity in the model itself: the controller's joint PD has to.
-->
<mujoco model="torque_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <joint damping="0.5" armature="0.05" frictionloss="0.05"/>
    <!-- conaffinity 0: the arm touches the world but never itself -->
    <geom type="capsule" rgba="0.7 0.7 0.75 1" contype="1" conaffinity="0"/>
    <motor ctrlrange="-150 150"/>
    <default class="wrist">
      <motor ctrlrange="-30 30"/>
    </default>
    <default class="finger">
      <joint type="slide" axis="0 1 0" range="0 0.04" damping="5" armature="0.01" frictionloss="0"/>
      <geom type="box" size="0.008 0.006 0.025" rgba="0.2 0.2 0.2 1"/>
      <motor ctrlrange="-20 20"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" conaffinity="1" size="2 2 0.05" rgba="0.3 0.3 0.3 1"/>
    <body name="base" pos="0 0 0">
      <geom name="base_geom" type="cylinder" size="0.08 0.05" pos="0 0 0.05" mass="5"/>
      <body name="link1" pos="0 0 0.1">
        <joint name="yaw" axis="0 0 1" range="-3 3"/>
        <inertial pos="0 0 0.1" mass="3" diaginertia="0.02 0.02 0.01"/>
        <geom name="link1_geom" size="0.06" fromto="0 0 0 0 0 0.2"/>
        <body name="link2" pos="0 0 0.2">
          <joint name="shoulder" axis="0 1 0" range="-2 2"/>
          <inertial pos="0 0 0.2" mass="2.5" diaginertia="0.04 0.04 0.005"/>
          <geom name="link2_geom" size="0.05" fromto="0 0 0 0 0 0.4"/>
          <body name="link3" pos="0 0 0.4">
            <joint name="elbow" axis="0 1 0" range="-2.6 2.6"/>
            <inertial pos="0 0 0.17" mass="2" diaginertia="0.025 0.025 0.003"/>
            <geom name="link3_geom" size="0.045" fromto="0 0 0 0 0 0.35"/>
            <body name="link4" pos="0 0 0.35">
              <joint name="wrist_roll1" axis="0 0 1" range="-3 3"/>
              <inertial pos="0 0 0.03" mass="1" diaginertia="0.002 0.002 0.001"/>
              <geom name="link4_geom" size="0.04" fromto="0 0 0 0 0 0.06"/>
              <body name="link5" pos="0 0 0.06">
                <joint name="wrist_pitch" axis="0 1 0" range="-2.2 2.2"/>
                <inertial pos="0 0 0.03" mass="0.8" diaginertia="0.0015 0.0015 0.0008"/>
                <geom name="link5_geom" size="0.035" fromto="0 0 0 0 0 0.06"/>
                <body name="hand" pos="0 0 0.06">
                  <joint name="wrist_roll2" axis="0 0 1" range="-3 3"/>
                  <inertial pos="0 0 0.03" mass="0.5" diaginertia="0.001 0.001 0.0005"/>
                  <geom name="hand_geom" type="box" size="0.02 0.06 0.02" pos="0 0 0.02"/>
                  <site name="tcp" pos="0 0 0.1" size="0.005"/>
                  <body name="left_finger" pos="0 0 0.04">
                    <joint name="left_finger_joint" class="finger"/>
                    <inertial pos="0 0 0.025" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <geom name="left_finger_geom" class="finger" pos="0 0.006 0.035"/>
                  </body>
                  <body name="right_finger" pos="0 0 0.04" quat="0 0 0 1">
                    <joint name="right_finger_joint" class="finger"/>
                    <inertial pos="0 0 0.025" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <geom name="right_finger_geom" class="finger" pos="0 0.006 0.035"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <body name="table" pos="0.5 0 0.2">
      <geom name="table_top" type="box" conaffinity="1" size="0.3 0.4 0.02"/>
    </body>
    <body name="box" pos="0.5 0.2 0.245">
      <freejoint name="box_joint"/>
      <geom name="box_geom" type="box" conaffinity="1" size="0.025 0.025 0.025" mass="0.1" rgba="0.8 0.2 0.2 1"/>
    </body>
  </worldbody>

  <contact>
    <exclude body1="hand" body2="left_finger"/>
    <exclude body1="hand" body2="right_finger"/>
  </contact>

  <tendon>
    <fixed name="split">
      <joint joint="left_finger_joint" coef="0.5"/>
      <joint joint="right_finger_joint" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint joint1="left_finger_joint" joint2="right_finger_joint" solimp="0.95 0.99 0.001" solref="0.005 1"/>
  </equality>

  <actuator>
    <motor name="yaw_motor" joint="yaw"/>
    <motor name="shoulder_motor" joint="shoulder"/>
    <motor name="elbow_motor" joint="elbow"/>
    <motor name="wrist_roll1_motor" joint="wrist_roll1" class="wrist"/>
    <motor name="wrist_pitch_motor" joint="wrist_pitch" class="wrist"/>
    <motor name="wrist_roll2_motor" joint="wrist_roll2" class="wrist"/>
    <!-- Positive force opens: the top of the ctrl range is open, as mjteleop's gripper mapping expects. -->
    <motor name="gripper_motor" tendon="split" class="finger"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0.6 1.6 0 0.94 0 0.04 0.04  0.5 0.2 0.245 1 0 0 0"/>
  </keyframe>
</mujoco>
