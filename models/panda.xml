<!--
  Franka Emika Panda arm, written for mjteleop from Franka's public numbers: modified DH
  kinematics, joint position/velocity/torque limits, identified link masses. Primitive geometry
  only; no external files. Names follow robosuite's Panda (link1, joint1, torq_j1, right_hand);
  scenes attach this model with the prefix "robot0_"; it attaches its gripper (panda_gripper.xml)
  at right_hand with the prefix "gripper0_right_", as robosuite composes a robot and its gripper.

  Each body's pos/quat is the modified-DH step of its joint: Rx(alpha) Tx(a) Rz(theta) Tz(d),
  i.e. pos = (a, -sin(alpha) d, cos(alpha) d) and quat = rotation about x by alpha.

  Every shape is there twice, as robosuite models do: a visual geom (group 1, no contacts) and a
  collision geom (group 0, transparent), so robosuite's renderers, which hide group 0, show the arm.
  The joints are driven by torque motors named as robosuite's (torq_j1..7, Franka's torque limits):
  mjteleop's joint PD and robosuite's OSC both write torques into them, and both add the gravity
  torques themselves, so no body has gravcomp.
-->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <asset>
    <model name="panda_gripper" file="panda_gripper.xml"/>
  </asset>

  <default>
    <default class="panda">
      <!-- Joint limits engage 0.02 rad early and stiffly, so contact loads beyond the torque limits
           cannot push a joint past its published range. -->
      <joint armature="0.1" damping="1" frictionloss="0.1" margin="0.02" solreflimit="0.004 1"/>
      <motor ctrlrange="-87 87"/>
      <geom density="0" condim="3"/>
      <default class="collision">
        <geom contype="1" conaffinity="0" group="0" rgba="0.5 0.5 0.5 0"/>
      </default>
      <default class="white">
        <geom contype="0" conaffinity="0" group="1" material="panda_white"/>
      </default>
      <default class="grey">
        <geom contype="0" conaffinity="0" group="1" material="panda_grey"/>
      </default>
      <default class="wrist">
        <motor ctrlrange="-12 12"/>
      </default>
    </default>
  </default>

  <asset>
    <!-- the colours of robosuite's Panda meshes (Franka's white links and dark joints) -->
    <material name="panda_white" rgba="1 1 1 1" specular="0.5" shininess="0.45"/>
    <material name="panda_grey" rgba="0.25098 0.25098 0.25098 1" specular="0.5" shininess="0.45"/>
  </asset>

  <worldbody>
    <body name="link0" childclass="panda">
      <inertial pos="-0.04 0 0.06" mass="3.06" diaginertia="0.014 0.014 0.0075"/>
      <geom class="white" name="link0_visual" type="cylinder" size="0.075 0.07" pos="-0.03 0 0.07"/>
      <geom class="grey" name="link0_visual1" type="box" size="0.11 0.09 0.01" pos="-0.03 0 0.01"/>
      <geom class="collision" name="link0_collision" type="cylinder" size="0.075 0.07" pos="-0.03 0 0.07"/>
      <geom class="collision" name="link0_collision1" type="box" size="0.11 0.09 0.01" pos="-0.03 0 0.01"/>

      <!-- J1: a 0, d 0.333, alpha 0 -->
      <body name="link1" pos="0 0 0.333">
        <inertial pos="0 -0.03 -0.1" mass="4.97" diaginertia="0.0418 0.0418 0.0089"/>
        <joint name="joint1" axis="0 0 1" range="-2.8973 2.8973"/>
        <geom class="white" name="link1_visual" type="capsule" size="0.06" fromto="0 0 -0.19 0 0 -0.04"/>
        <geom class="grey" name="link1_visual1" type="cylinder" size="0.06 0.055" quat="1 1 0 0"/>
        <geom class="collision" name="link1_collision" type="capsule" size="0.06" fromto="0 0 -0.19 0 0 -0.04"/>
        <geom class="collision" name="link1_collision1" type="cylinder" size="0.06 0.055" quat="1 1 0 0"/>

        <!-- J2: a 0, d 0, alpha -pi/2 -->
        <body name="link2" quat="1 -1 0 0">
          <inertial pos="0 -0.07 0.03" mass="0.646" diaginertia="0.0027 0.0027 0.0012"/>
          <joint name="joint2" axis="0 0 1" range="-1.7628 1.7628"/>
          <geom class="white" name="link2_visual" type="capsule" size="0.06" fromto="0 0 0 0 -0.17 0"/>
          <geom class="collision" name="link2_collision" type="capsule" size="0.06" fromto="0 0 0 0 -0.17 0"/>

          <!-- J3: a 0, d 0.316, alpha pi/2 -->
          <body name="link3" pos="0 -0.316 0" quat="1 1 0 0">
            <inertial pos="0.04 0.03 -0.07" mass="3.23" diaginertia="0.0197 0.0197 0.0058"/>
            <joint name="joint3" axis="0 0 1" range="-2.8973 2.8973"/>
            <geom class="white" name="link3_visual" type="capsule" size="0.06" fromto="0 0 -0.15 0 0 -0.03"/>
            <geom class="white" name="link3_visual1" type="capsule" size="0.055" fromto="0 0 0 0.0825 0 0"/>
            <geom class="collision" name="link3_collision" type="capsule" size="0.06" fromto="0 0 -0.15 0 0 -0.03"/>
            <geom class="collision" name="link3_collision1" type="capsule" size="0.055" fromto="0 0 0 0.0825 0 0"/>

            <!-- J4: a 0.0825, d 0, alpha pi/2 -->
            <body name="link4" pos="0.0825 0 0" quat="1 1 0 0">
              <inertial pos="-0.04 0.05 0.03" mass="3.59" diaginertia="0.0219 0.0219 0.0065"/>
              <joint name="joint4" axis="0 0 1" range="-3.0718 -0.0698"/>
              <geom class="grey" name="link4_visual" type="cylinder" size="0.06 0.06"/>
              <geom class="white" name="link4_visual1" type="capsule" size="0.055" fromto="0 0 0 -0.0825 0.09 0"/>
              <geom class="collision" name="link4_collision" type="cylinder" size="0.06 0.06"/>
              <geom class="collision" name="link4_collision1" type="capsule" size="0.055" fromto="0 0 0 -0.0825 0.09 0"/>

              <!-- J5: a -0.0825, d 0.384, alpha -pi/2 -->
              <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                <inertial pos="0 0.04 -0.11" mass="1.23" diaginertia="0.0103 0.0103 0.0022"/>
                <joint name="joint5" axis="0 0 1" range="-2.8973 2.8973"/>
                <geom class="white" name="link5_visual" type="capsule" size="0.055" fromto="0 0 -0.29 0 0 -0.06"/>
                <geom class="white" name="link5_visual1" type="capsule" size="0.035" fromto="0 0.075 -0.23 0 0.075 -0.07"/>
                <geom class="collision" name="link5_collision" type="capsule" size="0.055" fromto="0 0 -0.29 0 0 -0.06"/>
                <geom class="collision" name="link5_collision1" type="capsule" size="0.035" fromto="0 0.075 -0.23 0 0.075 -0.07"/>

                <!-- J6: a 0, d 0, alpha pi/2 -->
                <body name="link6" quat="1 1 0 0">
                  <inertial pos="0.06 0.01 0" mass="1.67" diaginertia="0.0042 0.0042 0.0021"/>
                  <joint name="joint6" axis="0 0 1" range="-0.0175 3.7525"/>
                  <geom class="grey" name="link6_visual" type="cylinder" size="0.055 0.05"/>
                  <geom class="white" name="link6_visual1" type="capsule" size="0.045" fromto="0 0 0 0.088 0 0"/>
                  <geom class="collision" name="link6_collision" type="cylinder" size="0.055 0.05"/>
                  <geom class="collision" name="link6_collision1" type="capsule" size="0.045" fromto="0 0 0 0.088 0 0"/>

                  <!-- J7: a 0.088, d 0, alpha pi/2 -->
                  <body name="link7" pos="0.088 0 0" quat="1 1 0 0">
                    <inertial pos="0 0 0.08" mass="0.736" diaginertia="0.0011 0.0011 0.0009"/>
                    <joint name="joint7" axis="0 0 1" range="-2.8973 2.8973"/>
                    <geom class="white" name="link7_visual" type="cylinder" size="0.045 0.045" pos="0 0 0.035"/>
                    <geom class="grey" name="link7_visual1" type="cylinder" size="0.04 0.013" pos="0 0 0.094"/>
                    <geom class="collision" name="link7_collision" type="cylinder" size="0.045 0.045" pos="0 0 0.035"/>
                    <geom class="collision" name="link7_collision1" type="cylinder" size="0.04 0.013" pos="0 0 0.094"/>

                    <!-- Flange, as robosuite's right_hand: 0.1065 past link7 (Franka: 0.107), turned -45
                         degrees about z with robosuite's quaternion. The gripper is attached here. -->
                    <body name="right_hand" pos="0 0 0.1065" quat="0.924 0 0 -0.383">
                      <camera name="eye_in_hand" pos="0.05 0 0" quat="0 0.707108 0.707108 0" fovy="75"/>
                      <attach model="panda_gripper" body="right_gripper" prefix="gripper0_right_"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor class="panda" name="torq_j1" joint="joint1"/>
    <motor class="panda" name="torq_j2" joint="joint2"/>
    <motor class="panda" name="torq_j3" joint="joint3"/>
    <motor class="panda" name="torq_j4" joint="joint4"/>
    <motor class="wrist" name="torq_j5" joint="joint5"/>
    <motor class="wrist" name="torq_j6" joint="joint6"/>
    <motor class="wrist" name="torq_j7" joint="joint7"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0.19635 0 -2.61799 0 2.94159 0.785398 0.04 -0.04" ctrl="0 0 0 0 0 0 0 0.04 -0.04"/>
  </keyframe>
</mujoco>
