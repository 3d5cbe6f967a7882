"""robosuite 1.5.2's own arms, as its wheel ships them, with gym-hil's Robotiq 2F-85 attached: Lift through the CLI.

robosuite's arm files carry their flange as the body ``right_hand`` (Kinova Gen3: 6 cm past the last
link and turned over), not at the last link's frame, and its Kinova Gen3 has 32/13 Nm motors that
the 2F-85 at the table's centre nearly saturates: both must work with only the robot flags.
"""

from __future__ import annotations

import re

import mujoco
import numpy as np
import pytest

from data_files import cli
from mjteleop.sim.compose import CompositionError, RobotOptions, task_scene
from side_env import GYM_HIL, ROBOSUITE_WHEEL


def robosuite_arm(name: str) -> str:
    return str(ROBOSUITE_WHEEL.extracted() / "robosuite" / "models" / "assets" / "robots" / name / "robot.xml")


def hil_gripper() -> str:
    return str(GYM_HIL.extracted() / "gym_hil" / "assets" / "panda.xml")


@pytest.mark.parametrize("arm", ["kinova3", "iiwa"])
def test_robosuite_arms_with_a_2f85_lift_through_the_cli(arm):
    proc = cli("lift", "--robot-xml", robosuite_arm(arm), "--gripper-xml", hil_gripper(), "--ee-site", "pinch",
               "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", "10", timeout=900)
    assert proc.returncode == 0, proc.stderr
    successes = len(re.findall(r"^episode \d+: success", proc.stdout, re.M))
    print(f"robosuite {arm} + gym-hil 2F-85: {successes} of 10 Lift episodes lifted")
    assert "attached at the robot's body 'right_hand'" in proc.stdout
    assert "Traceback" not in proc.stderr and "WARNING" not in proc.stdout + proc.stderr  # no unstable simulation
    assert successes >= 9


def test_the_gripper_sits_on_robosuites_flange_frame():
    """Kinova Gen3: the 2F-85's mount frame is right_hand's frame (6.15 cm out, z away from the wrist), not Bracelet_Link's."""
    scene, _, notes = task_scene("lift", RobotOptions(robot_xml=robosuite_arm("kinova3"), gripper_xml=hil_gripper(),
                                                      ee_site="pinch"))
    model, data = scene.model, scene.data
    mujoco.mj_kinematics(model, data)
    hand, bracelet = model.body("robot0_right_hand").id, model.body("robot0_Bracelet_Link").id
    mount = model.body("robot0_gripper0_attachment").id
    np.testing.assert_allclose(data.xpos[mount], data.xpos[hand], atol=1e-9)
    np.testing.assert_allclose(data.xmat[mount], data.xmat[hand], atol=1e-9)
    out = data.xmat[bracelet].reshape(3, 3).T @ (data.xpos[mount] - data.xpos[bracelet])
    print(notes[0], f"; mount {np.round(out * 1e3, 2)} mm in Bracelet_Link's frame")
    np.testing.assert_allclose(out, [0.0, 0.0, -0.0615], atol=1e-6)


def test_flange_names_where_the_gripper_goes():
    scene, _, notes = task_scene("lift", RobotOptions(robot_xml=robosuite_arm("kinova3"), gripper_xml=hil_gripper(),
                                                      ee_site="pinch", flange="Bracelet_Link"))
    assert "attached at the robot's body 'Bracelet_Link'" in notes[0]
    scene, _, notes = task_scene("lift", RobotOptions(robot_xml=robosuite_arm("iiwa"), gripper_xml=hil_gripper(),
                                                      ee_site="pinch", flange="right_hand"))
    assert "attached at the robot's body 'right_hand'" in notes[0]
    with pytest.raises(CompositionError, match="--flange 'palm': the robot has no site or body of that name; its sites: right_center"):
        task_scene("lift", RobotOptions(robot_xml=robosuite_arm("kinova3"), gripper_xml=hil_gripper(), ee_site="pinch",
                                        flange="palm"))


@pytest.mark.parametrize("args, message", [
    (["--flange", "right_hand"], "--flange says where --gripper-xml attaches: add --gripper-xml PATH"),
    (["--flange", "nowhere", "--gripper-xml", None], "--flange 'nowhere': the robot has no site or body of that name"),
])
def test_flange_mistakes_are_one_line(args, message):
    args = [hil_gripper() if a is None else a for a in args]
    proc = cli("lift", "--robot-xml", robosuite_arm("kinova3"), "--ee-site", "pinch", *args, "--device", "scripted",
               "--render", "none", "--episodes", "1")
    print(proc.stderr)
    assert proc.returncode == 2 and message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_a_saturated_torque_pd_keeps_its_direction():
    """Kinova Gen3 + 2F-85: a 0.3 rad jump of every joint target asks for more than the 32/13 Nm motors give.

    The PD part is scaled for all joints together until the first motor is at its limit, so the
    torque beyond gravity stays parallel to the PD's; MuJoCo's joint-by-joint clipping did not.
    (The Python driver, whose controls are the torques; the native driver's twin is in test_sim_native.py.)
    """
    from mjteleop.env import TeleopEnv
    from mjteleop.sim.actuation import PDGains

    scene, robot, _ = task_scene("lift", RobotOptions(robot_xml=robosuite_arm("kinova3"), gripper_xml=hil_gripper(),
                                                      ee_site="pinch"))
    env = TeleopEnv("lift", robot=robot, scene=scene, gains=PDGains(driver="python"))
    env.reset(0)
    model, data, arm, driver = env.model, env.data, env.arm, env.controller.driver
    mujoco.mj_forward(model, data)
    q = data.qpos[arm.qpos_adr].copy()
    target = q + 0.3
    driver.write(target)
    ctrl = data.ctrl[arm.actuator_ids].copy()
    hold = data.qfrc_bias[arm.dof_adr]
    pd = driver.inertia @ (driver.kp * (target - q) - driver.kd * data.qvel[arm.dof_adr])
    limits = model.actuator_ctrlrange[arm.actuator_ids, 1]
    applied = ctrl - hold
    cosine = applied @ pd / (np.linalg.norm(applied) * np.linalg.norm(pd))
    scale = np.linalg.norm(applied) / np.linalg.norm(pd)
    print(f"asked {np.round(np.abs(hold + pd) / limits, 1)} x the limits; written {np.round(np.abs(ctrl) / limits, 3)}; "
          f"PD scaled by {scale:.4f}, cosine to the PD {cosine:.9f}")
    assert np.max(np.abs(hold + pd) / limits) > 2.0  # far beyond what the motors give
    assert np.all(np.abs(ctrl) <= limits + 1e-9) and np.isclose(np.max(np.abs(ctrl) / limits), 1.0)
    assert cosine > 1 - 1e-9 and 0.0 < scale < 1.0
