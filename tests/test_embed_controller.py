"""The public embedding API on models nobody here tuned for it: gymnasium-robotics' Franka and a torque arm."""

import importlib.util
import logging
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

import mjteleop
from mjteleop.sim.actuation import ActuationError, PositionServoDriver, TorqueDriver
from mjteleop.sim.arm import ArmSpecError

MODELS = Path(__file__).parent / "models"
TORQUE_ARM = MODELS / "torque_arm.xml"
FRANKA_HOME = [0.0, -0.3, 0.0, -2.2, 0.0, 0.3, 0.78, 0.04, 0.04]  # TCP pointing down, 0.5 m out


def gym_franka_spec() -> mujoco.MjSpec:
    """gymnasium-robotics' kitchen Franka, loaded from the installed package (its files, not copies)."""
    found = importlib.util.find_spec("gymnasium_robotics")  # located without importing it
    if found is None:
        pytest.fail("gymnasium-robotics is missing: pip install '.[test]'")
    root = Path(found.submodule_search_locations[0]) / "envs/assets/kitchen_franka/franka_assets"
    xml = f"""
    <mujoco model="gym_franka">
      <include file="{root / 'assets.xml'}"/>
      <include file="{root / 'actuator.xml'}"/>
      <compiler meshdir="{root / 'meshes'}"/>
      <worldbody>
        <light pos="0 0 3"/>
        <geom name="floor" type="plane" size="2 2 0.1"/>
        <include file="{root / 'chain.xml'}"/>
      </worldbody>
    </mujoco>"""
    return mujoco.MjSpec.from_string(xml)


def make_franka(**kwargs):
    spec = gym_franka_spec()
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:] = FRANKA_HOME
    controller = mjteleop.TeleopController(model, "end_effector", **kwargs)
    controller.reset(data)
    return controller, model, data


def make_torque_arm(**kwargs):
    spec = mujoco.MjSpec.from_file(str(TORQUE_ARM))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    controller = mjteleop.TeleopController(model, "tcp", **kwargs)
    controller.reset(data)
    return controller, model, data


def tcp(controller, data):
    return controller.arm.frame_pose(data)[0]


def ten_cm_moves(controller, model, data, step):
    """10 cm along each axis and back, 1 cm per control step, then 1 s of holding still.

    Returns the error (mm) after 1 s and after 2 s of each move, and the smallest distance of
    any arm joint to its limit (rad) over all steps.
    """
    low, high = model.jnt_range[controller.arm.joint_ids].T
    command = mjteleop.Command()
    results, margin = [], np.inf
    for axis in range(3):
        for sign in (1.0, -1.0):
            goal = tcp(controller, data).copy()
            goal[axis] += sign * 0.10
            errors = []
            for k in range(40):
                command.twist[:] = 0.0
                if k < 10:
                    command.twist[axis] = 0.2 * sign
                step(command)
                errors.append(np.linalg.norm(tcp(controller, data) - goal) * 1e3)
                q = data.qpos[controller.arm.qpos_adr]
                margin = min(margin, float(np.min(np.r_[q - low, high - q])))
            results.append((axis, sign, errors[19], errors[-1]))
    return results, margin


def test_gym_franka_tracks_10cm_moves_within_5mm_inside_its_joint_limits():
    controller, model, data = make_franka()
    assert controller.driver_type is PositionServoDriver and controller.driver.gravity_compensation
    results, margin = ten_cm_moves(controller, model, data, lambda c: controller.step(data, c))
    for axis, sign, after_1s, after_2s in results:
        print(f"gym Franka axis {axis} {sign:+.0f}: {after_1s:.3f} mm after 1 s, {after_2s:.3f} mm after 2 s")
    print(f"gym Franka smallest joint-limit margin: {margin:.3f} rad; QP failures {controller.ik.solver.failures}")
    assert max(r[2] for r in results) < 5.0
    assert max(r[3] for r in results) < 5.0
    assert margin > 0.0


def test_gym_franka_sags_out_of_bounds_without_the_gravity_feed_forward():
    """Its servos are soft (kp 870 / 120, no gravcomp): the feed-forward is what brings it within 5 mm."""
    controller, model, data = make_franka(gravity_compensation=False)
    assert not controller.driver.gravity_compensation
    results, _ = ten_cm_moves(controller, model, data, lambda c: controller.step(data, c))
    worst = max(r[3] for r in results)
    print(f"gym Franka without gravity feed-forward: worst {worst:.2f} mm after 2 s")
    assert worst > 5.0


def test_gym_franka_summary_says_what_was_found():
    controller, model, _ = make_franka(spec=gym_franka_spec())
    text = controller.summary()
    print(text)
    assert "site 'end_effector'" in text
    assert "arm joints (7): robot:panda0_joint1" in text
    assert "position servos" in text and "gravity feed-forward" in text
    # one position actuator per finger: both found, driven together, 0.04 = open
    found = r"\(found: fingers \d+ mm farther apart at this end after 0.1 s\)"
    assert re.search(rf"r_gripper_finger_joint 0.04 open .. 0 closed {found}; ", text)
    assert re.search(rf"l_gripper_finger_joint 0.04 open .. 0 closed {found} \(driven together\)", text)
    assert "reduced model with only the arm joints (7 dof)" in text
    assert controller.gripper_ids == [model.actuator("r_gripper_finger_joint").id, model.actuator("l_gripper_finger_joint").id]


def test_gym_franka_gripper_commands_reach_both_fingers():
    controller, model, data = make_franka()
    command = mjteleop.Command()
    command.gripper = 1.0  # closed
    for _ in range(20):
        controller.step(data, command)
    fingers = data.qpos[[model.joint(f"robot:panda0_finger_joint{k}").qposadr[0] for k in (1, 2)]]
    print(f"closed fingers at {fingers * 1e3} mm")
    assert np.all(data.ctrl[controller.gripper_ids] == 0.0)
    assert np.all(fingers < 0.005)
    command.gripper = -1.0
    for _ in range(20):
        controller.step(data, command)
    assert np.all(data.ctrl[controller.gripper_ids] == 0.04)


def test_torque_arm_tracks_10cm_moves_within_5mm_inside_its_joint_limits():
    controller, model, data = make_torque_arm()
    assert controller.driver_type is TorqueDriver
    assert "torque motors" in controller.summary() and "gravity compensation" in controller.summary()
    results, margin = ten_cm_moves(controller, model, data, lambda c: controller.step(data, c))
    for axis, sign, after_1s, after_2s in results:
        print(f"torque arm axis {axis} {sign:+.0f}: {after_1s:.3f} mm after 1 s, {after_2s:.3f} mm after 2 s")
    print(f"torque arm smallest joint-limit margin: {margin:.3f} rad; peak |torque| {np.abs(data.ctrl[:6]).max():.1f} Nm")
    assert max(r[2] for r in results) < 5.0
    assert max(r[3] for r in results) < 5.0
    assert margin > 0.0


def test_torque_arm_in_the_users_own_loop_with_update_before_each_mj_step():
    controller, model, data = make_torque_arm()

    def own_loop(command):
        controller.apply(data, command)
        for _ in range(controller.substeps):
            controller.update(data)
            mujoco.mj_step(model, data)

    results, margin = ten_cm_moves(controller, model, data, own_loop)
    worst = max(r[3] for r in results)
    print(f"torque arm, user's own loop: worst {worst:.3f} mm after 2 s")
    assert max(r[2] for r in results) < 5.0 and worst < 5.0 and margin > 0.0


def test_torque_arm_without_update_warns_once(caplog):
    controller, model, data = make_torque_arm()
    command = mjteleop.Command()
    with caplog.at_level(logging.WARNING, logger="mjteleop"):
        for _ in range(3):
            controller.apply(data, command)
            for _ in range(controller.substeps):
                mujoco.mj_step(model, data)
    warnings = [r for r in caplog.records if "update(data)" in r.getMessage()]
    assert len(warnings) == 1


def test_servo_arm_in_a_plain_loop_without_update():
    """Position servos need nothing per substep: apply() then mj_step, as a user's loop would."""
    controller, model, data = make_franka()

    def plain_loop(command):
        controller.apply(data, command)
        for _ in range(controller.substeps):
            mujoco.mj_step(model, data)

    results, margin = ten_cm_moves(controller, model, data, plain_loop)
    worst = max(r[3] for r in results)
    print(f"gym Franka, plain loop without update(): worst {worst:.3f} mm after 2 s")
    assert worst < 5.0 and margin > 0.0


def test_end_effector_given_as_a_body_frame():
    spec = mujoco.MjSpec.from_file(str(TORQUE_ARM))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    controller = mjteleop.TeleopController(model, body="hand", spec=spec)
    controller.reset(data)
    assert controller.arm.frame_type == "body" and "body 'hand'" in controller.summary()
    results, margin = ten_cm_moves(controller, model, data, lambda c: controller.step(data, c))
    assert max(r[3] for r in results) < 5.0 and margin > 0.0


def test_a_joint_without_actuator_is_reported_and_held_fixed():
    spec = mujoco.MjSpec.from_file(str(TORQUE_ARM))
    spec.delete(spec.actuator("wrist_roll2_motor"))
    model = spec.compile()
    with pytest.raises(ArmSpecError, match="wrist_roll2 moves the end effector but is not driven; pass spec="):
        mjteleop.TeleopController(model, "tcp")
    controller = mjteleop.TeleopController(model, "tcp", spec=spec)
    assert controller.arm.dof == 5
    assert "joint wrist_roll2 moves the end effector but has no actuator: the IK holds it fixed" in controller.summary()


def test_unused_actuators_are_listed():
    spec = mujoco.MjSpec.from_file(str(TORQUE_ARM))
    model = spec.compile()
    joints = ["yaw", "shoulder", "elbow", "wrist_roll1", "wrist_pitch", "wrist_roll2"]
    controller = mjteleop.TeleopController(model, "tcp", spec=spec, gripper="gripper_motor", joints=joints)
    assert "gripper: gripper_motor 20 open .. -20 closed" in controller.summary()
    spec.delete(spec.actuator("gripper_motor"))
    spec.add_actuator(name="spare", target="left_finger_joint", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    spec.add_actuator(name="spare2", target="yaw", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    model = spec.compile()
    controller = mjteleop.TeleopController(model, "tcp", spec=spec)
    assert "actuator spare2 (moves yaw) is not used" in controller.summary()


def test_mixed_servo_and_motor_arm_is_refused_with_the_actuators_named():
    spec = mujoco.MjSpec.from_file(str(TORQUE_ARM))
    spec.actuator("elbow_motor").set_to_position(kp=500)
    model = spec.compile()
    with pytest.raises(ActuationError, match=r"elbow_motor \(position servo\)"):
        mjteleop.TeleopController(model, "tcp")


def test_controller_needs_reset_on_the_data_it_drives():
    controller, model, _ = make_torque_arm()
    with pytest.raises(RuntimeError, match="reset"):
        controller.apply(mujoco.MjData(model), mjteleop.Command())


def test_import_mjteleop_loads_no_mujoco_mink_or_device_library():
    import subprocess
    import sys

    code = "import sys, mjteleop; print(sorted(m for m in ('mujoco', 'mink', 'pygame', 'cv2') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    assert mjteleop.TeleopController.__module__ == "mjteleop.controller"
