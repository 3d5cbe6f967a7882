<!--
  A stand-in with the structure of MuJoCo Menagerie's franka_emika_panda/panda.xml, so the
  composition of `--robot menagerie-panda` is tested without network: meshdir "assets" relative
  to this file, its own <option>, default classes, joints joint1..7 and finger_joint1/2,
  general-actuator position servos actuator1..7, actuator8 on the tendon "split" with ctrl
  0..255 (255 = open), keyframe "home", end-effector body "hand" and no TCP site. Kinematics,
  limits and masses are Franka's public numbers; the geometry is primitive apart from one mesh.
-->
<mujoco model="panda">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <option integrator="implicit"/>

  <default>
    <default class="panda">
      <joint armature="0.1" damping="1" axis="0 0 1" range="-2.8973 2.8973"/>
      <general dyntype="none" biastype="affine" ctrlrange="-2.8973 2.8973" forcerange="-87 87"/>
      <default class="finger">
        <joint axis="0 1 0" type="slide" range="0 0.04"/>
      </default>
      <default class="visual">
        <geom type="mesh" contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="collision">
        <geom type="capsule" group="3"/>
        <default class="fingertip_pad">
          <geom type="box" size="0.0085 0.004 0.0085" pos="0 0.0055 0.0445"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material class="panda" name="white" rgba="1 1 1 1"/>
    <material class="panda" name="black" rgba="0.25 0.25 0.25 1"/>
    <mesh name="hand_shell" file="hand_shell.obj"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 2" mode="trackcom"/>
    <body name="link0" childclass="panda">
      <inertial mass="0.63" pos="-0.04 0 0.05" diaginertia="0.004 0.004 0.003"/>
      <geom class="collision" size="0.06" fromto="0 0 0.02 0 0 0.12"/>
      <body name="link1" pos="0 0 0.333">
        <inertial mass="4.97" pos="0 0 -0.05" diaginertia="0.7 0.7 0.01"/>
        <joint name="joint1"/>
        <geom class="collision" size="0.06" fromto="0 0 -0.19 0 0 -0.04"/>
        <body name="link2" quat="1 -1 0 0">
          <inertial mass="0.646" pos="0 -0.03 0" diaginertia="0.03 0.03 0.008"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom class="collision" size="0.06" fromto="0 0 0 0 -0.17 0"/>
          <body name="link3" pos="0 -0.316 0" quat="1 1 0 0">
            <joint name="joint3"/>
            <inertial mass="3.23" pos="0.03 0.04 -0.07" diaginertia="0.037 0.036 0.011"/>
            <geom class="collision" size="0.055" fromto="0 0 -0.15 0 0 -0.03"/>
            <body name="link4" pos="0.0825 0 0" quat="1 1 0 0">
              <inertial mass="3.59" pos="-0.05 0.1 0.03" diaginertia="0.026 0.02 0.028"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom class="collision" size="0.055" fromto="0 0 0 -0.0825 0.09 0"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                <inertial mass="1.23" pos="-0.01 0.04 -0.04" diaginertia="0.036 0.03 0.009"/>
                <joint name="joint5"/>
                <geom class="collision" size="0.055" fromto="0 0 -0.29 0 0 -0.06"/>
                <body name="link6" quat="1 1 0 0">
                  <inertial mass="1.67" pos="0.06 -0.01 -0.01" diaginertia="0.002 0.0044 0.0054"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom class="collision" size="0.045" fromto="0 0 0 0.088 0 0"/>
                  <body name="link7" pos="0.088 0 0" quat="1 1 0 0">
                    <inertial mass="0.736" pos="0.01 0 0.06" diaginertia="0.0125 0.01 0.0048"/>
                    <joint name="joint7"/>
                    <geom class="collision" size="0.04" fromto="0 0 0.02 0 0 0.09"/>
                    <body name="link8" pos="0 0 0.107">
                      <body name="hand" quat="0.9238795 0 0 -0.3826834">
                        <inertial mass="0.73" pos="-0.01 0 0.03" diaginertia="0.001 0.0025 0.0017"/>
                        <geom mesh="hand_shell" material="white" class="visual"/>
                        <geom class="collision" size="0.025" fromto="0 -0.08 0.03 0 0.08 0.03"/>
                        <body name="left_finger" pos="0 0 0.0584">
                          <inertial mass="0.015" pos="0 0 0" diaginertia="2.4e-6 2.4e-6 7.5e-7"/>
                          <joint name="finger_joint1" class="finger"/>
                          <geom class="fingertip_pad" material="black"/>
                        </body>
                        <body name="right_finger" pos="0 0 0.0584" quat="0 0 0 1">
                          <inertial mass="0.015" pos="0 0 0" diaginertia="2.4e-6 2.4e-6 7.5e-7"/>
                          <joint name="finger_joint2" class="finger"/>
                          <geom class="fingertip_pad" material="black"/>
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
    </body>
  </worldbody>

  <contact>
    <exclude body1="link7" body2="link8"/>
  </contact>

  <tendon>
    <fixed name="split">
      <joint joint="finger_joint1" coef="0.5"/>
      <joint joint="finger_joint2" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint joint1="finger_joint1" joint2="finger_joint2" solimp="0.95 0.99 0.001" solref="0.005 1"/>
  </equality>

  <actuator>
    <general class="panda" name="actuator1" joint="joint1" gainprm="4500" biasprm="0 -4500 -450"/>
    <general class="panda" name="actuator2" joint="joint2" gainprm="4500" biasprm="0 -4500 -450" ctrlrange="-1.7628 1.7628"/>
    <general class="panda" name="actuator3" joint="joint3" gainprm="3500" biasprm="0 -3500 -350"/>
    <general class="panda" name="actuator4" joint="joint4" gainprm="3500" biasprm="0 -3500 -350" ctrlrange="-3.0718 -0.0698"/>
    <general class="panda" name="actuator5" joint="joint5" gainprm="2000" biasprm="0 -2000 -200" forcerange="-12 12"/>
    <general class="panda" name="actuator6" joint="joint6" gainprm="2000" biasprm="0 -2000 -200" forcerange="-12 12" ctrlrange="-0.0175 3.7525"/>
    <general class="panda" name="actuator7" joint="joint7" gainprm="2000" biasprm="0 -2000 -200" forcerange="-12 12"/>
    <!-- ctrl 0..255 spans each finger's 0..0.04 m: gain 0.04 * 100 / 255 against the bias stiffness 100 -->
    <general class="panda" name="actuator8" tendon="split" forcerange="-100 100" ctrlrange="0 255"
             gainprm="0.01568627451 0 0" biasprm="0 -100 -10"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0 -1.57079 0 1.57079 -0.7853 0.04 0.04" ctrl="0 0 0 -1.57079 0 1.57079 -0.7853 255"/>
  </keyframe>
</mujoco>
