<!--
  The Panda's parallel gripper, written for mjteleop: Franka's 0.73 kg hand, two fingers sliding
  0..0.04 m each, about 70 N per finger. Laid out and named as robosuite's panda_gripper.xml, so
  states and observations mean the same: the gripper frame right_gripper is turned -90 degrees
  about z from the flange it is attached to; finger_joint1 opens towards +0.04 and finger_joint2
  towards -0.04; the end effector is the site grip_site on body eef, 0.097 past the flange, between
  the pads. The arm (panda.xml) attaches it at its right_hand with the prefix "gripper0_right_".

  Visual geoms are group 1 without contacts, collision geoms group 0 and transparent, as in robosuite.
-->
<mujoco model="panda_gripper">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="gripper">
      <geom density="0" condim="3"/>
      <joint type="slide" axis="0 1 0" armature="0.01" damping="10"/>
      <!-- ctrl is the finger's joint position target (m); 1000 N/m, about 70 N at most. -->
      <position kp="1000" kv="30" forcerange="-70 70"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1" material="gripper_grey"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="0" group="0" rgba="0.5 0.5 0.5 0"/>
        <default class="pad">
          <geom type="box" friction="2 0.05 0.001" condim="4" solref="0.01 1" solimp="0.95 0.99 0.001"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <!-- robosuite's panda_gripper colours: a white hand, grey fingers -->
    <material name="gripper_white" rgba="1 1 1 1"/>
    <material name="gripper_grey" rgba="0.499 0.499 0.499 1"/>
  </asset>

  <worldbody>
    <body name="right_gripper" quat="0.707107 0 0 -0.707107" childclass="gripper">
      <inertial pos="0 0 0.03" mass="0.73" diaginertia="0.0027 0.0027 0.0006"/>
      <!-- visual shapes follow the outline of robosuite's hand and finger meshes -->
      <geom class="visual" name="hand_visual" type="box" size="0.1 0.02 0.0285" pos="0 0 0.0285" material="gripper_white"/>
      <geom class="visual" name="hand_visual2" type="box" size="0.097 0.012 0.0045" pos="0 0 0.0615" material="gripper_white"/>
      <geom class="visual" name="hand_visual1" type="cylinder" size="0.035 0.006" pos="0 0 0.006"/>
      <geom class="collision" name="hand_collision" type="box" size="0.1 0.022 0.026" pos="0 0 0.032"/>
      <geom class="collision" name="hand_collision1" type="cylinder" size="0.035 0.006" pos="0 0 0.006"/>

      <body name="eef" pos="0 0 0.097">
        <site name="grip_site" size="0.005" rgba="1 0.3 0.1 0.6" group="3"/>
      </body>

      <!-- Both fingers turned +90 degrees about z: they slide along the hand's long side. -->
      <body name="leftfinger" pos="0 0 0.052" quat="0.707107 0 0 0.707107">
        <inertial pos="0 0.01 0.03" mass="0.015" diaginertia="2.4e-06 2.4e-06 5e-07"/>
        <joint name="finger_joint1" range="0 0.04"/>
        <geom class="visual" name="finger1_visual" type="box" size="0.0105 0.01175 0.01175" pos="0 0.01425 0.01225"/>
        <geom class="visual" name="finger1_pad_visual" type="box" size="0.009 0.0075 0.01515" pos="0 0.0075 0.03915"/>
        <geom class="collision" name="finger1_collision" type="box" size="0.009 0.007 0.0275" pos="0 0.011 0.0275"/>
        <geom class="pad" name="finger1_pad_collision" size="0.009 0.002 0.01" pos="0 0.002 0.045"/>
      </body>
      <body name="rightfinger" pos="0 0 0.052" quat="0.707107 0 0 0.707107">
        <inertial pos="0 -0.01 0.03" mass="0.015" diaginertia="2.4e-06 2.4e-06 5e-07"/>
        <joint name="finger_joint2" range="-0.04 0"/>
        <geom class="visual" name="finger2_visual" type="box" size="0.0105 0.01175 0.01175" pos="0 -0.01425 0.01225"/>
        <geom class="visual" name="finger2_pad_visual" type="box" size="0.009 0.0075 0.01515" pos="0 -0.0075 0.03915"/>
        <geom class="collision" name="finger2_collision" type="box" size="0.009 0.007 0.0275" pos="0 -0.011 0.0275"/>
        <geom class="pad" name="finger2_pad_collision" size="0.009 0.002 0.01" pos="0 -0.002 0.045"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- The fingers open symmetrically: finger_joint1 = -finger_joint2. -->
    <joint name="finger_coupling" joint1="finger_joint1" joint2="finger_joint2" polycoef="0 -1 0 0 0"
           solimp="0.95 0.99 0.001" solref="0.005 1"/>
  </equality>

  <actuator>
    <position class="gripper" name="gripper_finger_joint1" joint="finger_joint1" ctrlrange="0 0.04"/>
    <position class="gripper" name="gripper_finger_joint2" joint="finger_joint2" ctrlrange="-0.04 0"/>
  </actuator>
</mujoco>
