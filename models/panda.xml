<!--
  Franka Emika Panda with parallel gripper, written for mjteleop from Franka's public numbers:
  modified DH kinematics, joint position/velocity/torque limits, identified link masses.
  Primitive geometry only; no external files. Bodies, joints and actuators carry short names
  (link1, joint1, actuator1); scenes attach this model with the prefix "robot0_".

  Each body's pos/quat is the modified-DH step of its joint: Rx(alpha) Tx(a) Rz(theta) Tz(d),
  i.e. pos = (a, -sin(alpha) d, cos(alpha) d) and quat = rotation about x by alpha.
-->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="panda">
      <!-- Joint limits engage 0.02 rad early and stiffly, so contact loads beyond the torque limits
           cannot push a joint past its published range. -->
      <joint armature="0.1" damping="1" frictionloss="0.1" margin="0.02" solreflimit="0.004 1"/>
      <position forcerange="-87 87" kp="4500" kv="450"/>
      <geom contype="1" conaffinity="0" group="0" density="0" condim="3"/>
      <default class="white">
        <geom rgba="0.95 0.95 0.95 1" material="panda_white"/>
      </default>
      <default class="grey">
        <geom rgba="0.25 0.25 0.27 1" material="panda_grey"/>
      </default>
      <default class="wrist">
        <position forcerange="-12 12" kp="2000" kv="200"/>
      </default>
      <default class="finger">
        <joint type="slide" axis="0 1 0" range="0 0.04" armature="0.01" damping="10" frictionloss="0" margin="0"/>
        <geom rgba="0.25 0.25 0.27 1" material="panda_grey"/>
        <default class="pad">
          <geom type="box" friction="2 0.05 0.001" condim="4" solref="0.01 1" solimp="0.95 0.99 0.001"
                rgba="0.1 0.1 0.1 1" material="panda_pad"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="panda_white" rgba="0.95 0.95 0.95 1" specular="0.5" shininess="0.5"/>
    <material name="panda_grey" rgba="0.25 0.25 0.27 1" specular="0.3" shininess="0.3"/>
    <material name="panda_pad" rgba="0.1 0.1 0.1 1" specular="0.1"/>
  </asset>

  <worldbody>
    <body name="link0" childclass="panda">
      <inertial pos="-0.04 0 0.06" mass="3.06" diaginertia="0.014 0.014 0.0075"/>
      <geom class="white" name="link0_c0" type="cylinder" size="0.075 0.07" pos="-0.03 0 0.07"/>
      <geom class="grey" name="link0_c1" type="box" size="0.11 0.09 0.01" pos="-0.03 0 0.01"/>

      <!-- J1: a 0, d 0.333, alpha 0 -->
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0 -0.03 -0.1" mass="4.97" diaginertia="0.0418 0.0418 0.0089"/>
        <joint name="joint1" axis="0 0 1" range="-2.8973 2.8973"/>
        <geom class="white" name="link1_c0" type="capsule" size="0.06" fromto="0 0 -0.19 0 0 -0.04"/>
        <geom class="grey" name="link1_c1" type="cylinder" size="0.06 0.055" quat="1 1 0 0"/>

        <!-- J2: a 0, d 0, alpha -pi/2 -->
        <body name="link2" quat="1 -1 0 0" gravcomp="1">
          <inertial pos="0 -0.07 0.03" mass="0.646" diaginertia="0.0027 0.0027 0.0012"/>
          <joint name="joint2" axis="0 0 1" range="-1.7628 1.7628"/>
          <geom class="white" name="link2_c0" type="capsule" size="0.06" fromto="0 0 0 0 -0.17 0"/>

          <!-- J3: a 0, d 0.316, alpha pi/2 -->
          <body name="link3" pos="0 -0.316 0" quat="1 1 0 0" gravcomp="1">
            <inertial pos="0.04 0.03 -0.07" mass="3.23" diaginertia="0.0197 0.0197 0.0058"/>
            <joint name="joint3" axis="0 0 1" range="-2.8973 2.8973"/>
            <geom class="white" name="link3_c0" type="capsule" size="0.06" fromto="0 0 -0.15 0 0 -0.03"/>
            <geom class="white" name="link3_c1" type="capsule" size="0.055" fromto="0 0 0 0.0825 0 0"/>

            <!-- J4: a 0.0825, d 0, alpha pi/2 -->
            <body name="link4" pos="0.0825 0 0" quat="1 1 0 0" gravcomp="1">
              <inertial pos="-0.04 0.05 0.03" mass="3.59" diaginertia="0.0219 0.0219 0.0065"/>
              <joint name="joint4" axis="0 0 1" range="-3.0718 -0.0698"/>
              <geom class="grey" name="link4_c0" type="cylinder" size="0.06 0.06"/>
              <geom class="white" name="link4_c1" type="capsule" size="0.055" fromto="0 0 0 -0.0825 0.09 0"/>

              <!-- J5: a -0.0825, d 0.384, alpha -pi/2 -->
              <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0" gravcomp="1">
                <inertial pos="0 0.04 -0.11" mass="1.23" diaginertia="0.0103 0.0103 0.0022"/>
                <joint name="joint5" axis="0 0 1" range="-2.8973 2.8973"/>
                <geom class="white" name="link5_c0" type="capsule" size="0.055" fromto="0 0 -0.29 0 0 -0.06"/>
                <geom class="white" name="link5_c1" type="capsule" size="0.035" fromto="0 0.075 -0.23 0 0.075 -0.07"/>

                <!-- J6: a 0, d 0, alpha pi/2 -->
                <body name="link6" quat="1 1 0 0" gravcomp="1">
                  <inertial pos="0.06 0.01 0" mass="1.67" diaginertia="0.0042 0.0042 0.0021"/>
                  <joint name="joint6" axis="0 0 1" range="-0.0175 3.7525"/>
                  <geom class="grey" name="link6_c0" type="cylinder" size="0.055 0.05"/>
                  <geom class="white" name="link6_c1" type="capsule" size="0.045" fromto="0 0 0 0.088 0 0"/>

                  <!-- J7: a 0.088, d 0, alpha pi/2 -->
                  <body name="link7" pos="0.088 0 0" quat="1 1 0 0" gravcomp="1">
                    <inertial pos="0 0 0.08" mass="0.736" diaginertia="0.0011 0.0011 0.0009"/>
                    <joint name="joint7" axis="0 0 1" range="-2.8973 2.8973"/>
                    <geom class="white" name="link7_c0" type="cylinder" size="0.045 0.045" pos="0 0 0.035"/>
                    <geom class="grey" name="link7_c1" type="cylinder" size="0.04 0.013" pos="0 0 0.094"/>

                    <!-- Flange: d 0.107; the hand is rotated -pi/4 about z -->
                    <body name="hand" pos="0 0 0.107" euler="0 0 -0.78539816339744831" gravcomp="1">
                      <inertial pos="0 0 0.03" mass="0.73" diaginertia="0.0027 0.0027 0.0006"/>
                      <geom class="white" name="hand_c0" type="box" size="0.022 0.1 0.026" pos="0 0 0.032"/>
                      <geom class="grey" name="hand_c1" type="cylinder" size="0.035 0.006" pos="0 0 0.006"/>
                      <site name="tcp" pos="0 0 0.1034" size="0.005" rgba="1 0.3 0.1 0.6" group="3"/>
                      <camera name="eye_in_hand" pos="0.06 0 0.035" xyaxes="0 -1 0 -1 0 0" fovy="75"/>

                      <body name="left_finger" pos="0 0 0.0584" gravcomp="1">
                        <inertial pos="0 0.01 0.03" mass="0.015" diaginertia="2.4e-06 2.4e-06 5e-07"/>
                        <joint name="finger_joint1" class="finger"/>
                        <geom class="finger" name="left_finger_c0" type="box" size="0.009 0.007 0.0275" pos="0 0.011 0.0275"/>
                        <geom class="pad" name="left_pad" size="0.009 0.002 0.01" pos="0 0.002 0.045"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584" quat="0 0 0 1" gravcomp="1">
                        <inertial pos="0 0.01 0.03" mass="0.015" diaginertia="2.4e-06 2.4e-06 5e-07"/>
                        <joint name="finger_joint2" class="finger"/>
                        <geom class="finger" name="right_finger_c0" type="box" size="0.009 0.007 0.0275" pos="0 0.011 0.0275"/>
                        <geom class="pad" name="right_pad" size="0.009 0.002 0.01" pos="0 0.002 0.045"/>
                      </body>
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

  <tendon>
    <!-- Mean finger opening; the gripper actuator drives it, the equality keeps the fingers equal. -->
    <fixed name="split">
      <joint joint="finger_joint1" coef="0.5"/>
      <joint joint="finger_joint2" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="finger_coupling" joint1="finger_joint1" joint2="finger_joint2" polycoef="0 1 0 0 0"
           solimp="0.95 0.99 0.001" solref="0.005 1"/>
  </equality>

  <actuator>
    <position class="panda" name="actuator1" joint="joint1" ctrlrange="-2.8973 2.8973"/>
    <position class="panda" name="actuator2" joint="joint2" ctrlrange="-1.7628 1.7628"/>
    <position class="panda" name="actuator3" joint="joint3" ctrlrange="-2.8973 2.8973"/>
    <position class="panda" name="actuator4" joint="joint4" ctrlrange="-3.0718 -0.0698"/>
    <position class="wrist" name="actuator5" joint="joint5" ctrlrange="-2.8973 2.8973"/>
    <position class="wrist" name="actuator6" joint="joint6" ctrlrange="-0.0175 3.7525"/>
    <position class="wrist" name="actuator7" joint="joint7" ctrlrange="-2.8973 2.8973"/>
    <!-- ctrl is the opening of each finger in metres: 0 closed, 0.04 open; about 70 N per finger at most. -->
    <position class="panda" name="gripper" tendon="split" ctrlrange="0 0.04" kp="2000" kv="60" forcerange="-140 140"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0.19635 0 -2.61799 0 2.94159 0.785398 0.04 0.04"
         ctrl="0 0.19635 0 -2.61799 0 2.94159 0.785398 0.04"/>
  </keyframe>
</mujoco>
