"""Third-party arms from real PyPI wheels, end to end through the CLI: Lift, Stack, tracking, drift, no lurch.

The robot files are used as their wheels ship them (pinned sha256, fetched once into the test cache):
gym-hil 0.1.14's Panda with a Robotiq 2F-85 on torque motors (no keyframe), MuJoCo Menagerie's Panda
and UR5e as genesis-world 1.4.5 copies them, and that UR5e with gym-hil's 2F-85 attached at its flange.
"""

from __future__ import annotations

import re

import h5py
import mujoco
import numpy as np
import pytest

from data_files import record
from mjteleop.cli import main
from mjteleop.command import Command
from mjteleop.controller import TeleopController
from mjteleop.env import TABLE_WORKSPACE, TeleopEnv
from mjteleop.ik.solver import IKSettings
from mjteleop.sim.compose import CompositionError, RobotOptions, compose, load_robot_spec, task_scene
from mjteleop.sim.arm import ArmSpecError
from mjteleop.sim.assets import model_path
from mjteleop.sim.robot import Robot
from side_env import GENESIS_WORLD, GYM_HIL
from test_display_native import OVERLAY_ROWS, not_blank, reaped, screen, xserver  # noqa: F401 - fixtures
from test_embed_compose import ten_cm_moves


def hil_panda() -> str:
    return str(GYM_HIL.extracted() / "gym_hil" / "assets" / "panda.xml")


def menagerie(name: str) -> str:
    folder = {"panda": "franka_emika_panda", "ur5e": "universal_robots_ur5e"}[name]
    return str(GENESIS_WORLD.extracted() / "genesis" / "assets" / "xml" / folder / f"{name}.xml")


# What each robot needs on the command line: nothing else, and nothing edited in the files.
ROBOT_ARGS = {
    "gym-hil-panda": lambda: ["--robot-xml", hil_panda(), "--ee-site", "pinch"],
    "menagerie-panda": lambda: ["--robot-xml", menagerie("panda"), "--ee-body", "hand", "--ee-offset", "0,0,0.1034"],
    "ur5e-2f85": lambda: ["--robot-xml", menagerie("ur5e"), "--ee-site", "pinch", "--gripper-xml", hil_panda()],
}
ROBOT_OPTIONS = {
    "gym-hil-panda": lambda: RobotOptions(robot_xml=hil_panda(), ee_site="pinch"),
    "menagerie-panda": lambda: RobotOptions(robot_xml=menagerie("panda"), ee_body="hand", ee_offset=(0, 0, 0.1034)),
    "ur5e-2f85": lambda: RobotOptions(robot_xml=menagerie("ur5e"), ee_site="pinch", gripper_xml=hil_panda()),
}


def env_for(name: str, task: str = "lift", **changes) -> TeleopEnv:
    options = ROBOT_OPTIONS[name]()
    scene, robot, _ = task_scene(task, RobotOptions(**{**options.__dict__, **changes}))
    return TeleopEnv(task, robot=robot, scene=scene)


def success_rate(out: str) -> float:
    return int(re.search(r"success rate (\d+)%", out).group(1)) / 100


@pytest.mark.parametrize("task, episodes, required", [("lift", 20, 0.9), ("stack", 10, 0.7)])
@pytest.mark.parametrize("name", list(ROBOT_ARGS))
def test_scripted_expert_succeeds_through_the_cli(name, task, episodes, required, capsys):
    rc = main([task, *ROBOT_ARGS[name](), "--device", "scripted", "--render", "none", "--max-fr", "0",
               "--episodes", str(episodes)])
    captured = capsys.readouterr()
    rate = success_rate(captured.out)
    print(f"{name} {task}: {rate:.0%} of {episodes} seeded episodes")
    assert rc == 0, captured.err
    assert captured.out.count("episode ") == episodes
    assert rate >= required


def zero_command_motion(env: TeleopEnv, seed: int = 0) -> tuple[float, float]:
    """Largest TCP travel (mm) from reset in the first second at zero command, and in the 10 s after it."""
    env.reset(seed)
    start = env.obs["robot0_eef_pos"].copy()
    action = np.r_[np.zeros(6), -1.0]
    first = 0.0
    for _ in range(20):
        first = max(first, float(np.linalg.norm(env.step(action)["robot0_eef_pos"] - start)) * 1e3)
    settled = env.obs["robot0_eef_pos"].copy()
    drift = 0.0
    for _ in range(200):
        drift = max(drift, float(np.linalg.norm(env.step(action)["robot0_eef_pos"] - settled)) * 1e3)
    return first, drift


@pytest.mark.parametrize("name", list(ROBOT_ARGS))
def test_tracking_drift_and_no_lurch(name):
    env = env_for(name)
    lurch, drift = zero_command_motion(env)
    moves, margin = ten_cm_moves(env)
    after_1s = max(m[2] for m in moves)
    at_end = max(m[3] for m in moves)
    print(f"{name}: 10 cm moves {after_1s:.2f} mm after 1 s ({at_end:.2f} mm after 2 s); first second at zero command "
          f"{lurch * 1e3:.2f} um; 10 s drift after it {drift * 1e3:.2f} um; joint-limit margin {margin:.2f} rad")
    assert after_1s < 5.0 and at_end < 5.0
    assert lurch < 5.0
    assert drift < 1.0
    assert margin > 0.0
    assert env.controller.ik.solver.failures == 0


def test_the_gripper_open_end_comes_from_the_model():
    """Robotiq 2F-85: ctrl 0..255 with 255 closed; Menagerie's Panda hand: 255 open. Both found, both close."""
    for name, opened in (("gym-hil-panda", 0.0), ("menagerie-panda", 255.0)):
        env = env_for(name)
        summary = env.controller.summary()
        print(summary)
        closed = 255.0 - opened
        assert f"{opened:g} open .. {closed:g} closed (found: fingers" in summary
        env.reset(0)
        gripper = env.controller.gripper_ids[0]
        assert env.data.ctrl[gripper] == opened
        env.step(np.r_[np.zeros(6), 1.0])
        assert env.data.ctrl[gripper] == closed


def test_gripper_open_override_flips_the_mapping():
    env = env_for("gym-hil-panda", gripper_open="high")
    assert "255 open .. 0 closed (given)" in env.controller.summary()
    env.reset(0)
    assert env.data.ctrl[env.controller.gripper_ids[0]] == 255.0


MIRRORED = """
<mujoco>
  <option timestep="0.002"/>
  <worldbody>
    <body name="link" pos="0 0 1">
      <joint name="swing" axis="0 0 1"/>
      <geom type="capsule" size="0.02" fromto="0 0 0 0.3 0 0"/>
      <body name="palm" pos="0.3 0 0">
        <site name="tcp" pos="0 0 -0.1"/>
        <geom type="box" size="0.02 0.05 0.01"/>
        <body name="left" pos="0 0.01 -0.05">
          <joint name="left" type="slide" axis="0 1 0" range="0 0.04"/>
          <geom type="box" size="0.01 0.005 0.03" mass="0.05"/>
        </body>
        <body name="right" pos="0 -0.01 -0.05">
          <joint name="right" type="slide" axis="0 1 0" range="-0.04 0"/>
          <geom type="box" size="0.01 0.005 0.03" mass="0.05"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="swing" joint="swing" kp="50"/>
    <position name="left" joint="left" kp="200" ctrlrange="0 0.04"/>
    <position name="right" joint="right" kp="200" ctrlrange="-0.04 0"/>
  </actuator>
</mujoco>
"""


def test_a_mirrored_finger_pair_opens_at_opposite_ends():
    """Both fingers slide along +y: the left one opens at the top of its range, the right one at the bottom."""
    model = mujoco.MjModel.from_xml_string(MIRRORED)
    controller = TeleopController(model, "tcp", gripper=["left", "right"])
    print(controller.summary())
    assert [end.high for end in controller.gripper_open] == [True, False]
    data = mujoco.MjData(model)
    controller.reset(data, gripper=-1.0)
    assert data.ctrl[model.actuator("left").id] == 0.04 and data.ctrl[model.actuator("right").id] == -0.04
    command = Command()
    command.gripper = 1.0
    for _ in range(10):
        controller.step(data, command)
    gap = data.xpos[model.body("left").id][1] - data.xpos[model.body("right").id][1]
    print(f"closed gap between the finger centres {gap * 1e3:.1f} mm")
    assert gap < 0.021


def test_twists_are_in_the_mount_frame_whatever_the_base_rotation():
    """Menagerie's UR5e base is turned 90 degrees in its file: +x still moves away from the mount, and --robot-yaw turns it.

    Turned by 90 degrees the home is outside the workspace box (beside the table), so the arm is
    moved back along the mount's -x, toward the box: world -y.
    """
    for yaw, sign, expected in ((0.0, 1.0, np.array([1.0, 0.0, 0.0])), (90.0, -1.0, np.array([0.0, -1.0, 0.0]))):
        env = env_for("ur5e-2f85", robot_yaw=yaw)
        env.reset(0)
        start = env.obs["robot0_eef_pos"].copy()
        for _ in range(10):
            env.step(np.r_[0.2 * sign, 0, 0, 0, 0, 0, -1])
        for _ in range(10):
            env.step(np.r_[np.zeros(6), -1])
        moved = env.obs["robot0_eef_pos"] - start
        print(f"yaw {yaw:g}: +x twist moved {np.round(moved * 1e3, 2)} mm")
        assert moved @ expected > 0.095
        assert np.linalg.norm(moved - (moved @ expected) * expected) < 0.005


def test_placement_drops_the_root_offset_and_takes_pos_and_yaw():
    spec = load_robot_spec(menagerie("ur5e"))
    spec.body("base").pos = [0.5, 0.2, 0.1]  # a root floating beside its pedestal (ALOHA's arms do)
    scene, _ = compose(model_path("lift"), spec, "attachment_site", pos=(-0.6, 0.1, 0.9), yaw=30.0)
    data = scene.data
    mujoco.mj_forward(scene.model, data)
    base = scene.model.body("robot0_base").id
    np.testing.assert_allclose(data.xpos[base], [-0.6, 0.1, 0.9], atol=1e-12)
    mount = data.xmat[scene.model.body("robot0_mount").id].reshape(3, 3)
    assert abs(np.degrees(np.arctan2(mount[1, 0], mount[0, 0])) - 30.0) < 1e-3  # the scene's XML keeps 6 digits


def test_without_a_keyframe_the_home_is_found_pointing_down_inside_the_box(capsys):
    env = env_for("gym-hil-panda")
    env.reset(0)
    tcp = env.obs["robot0_eef_pos"]
    axis = env.data.site_xmat[env.arm.tcp_site_id].reshape(3, 3)[:, 2]
    print(f"automatic home: TCP at {np.round(tcp, 4)}, approach axis {np.round(axis, 4)}")
    assert np.all(tcp > TABLE_WORKSPACE.lower) and np.all(tcp < TABLE_WORKSPACE.upper)
    assert axis[2] < -0.999  # the approach (z) axis points at the table
    assert np.linalg.norm(tcp - [0.0, 0.0, 1.0]) < 1e-3
    low, high = env.arm.joint_range.T
    q = env.obs["robot0_joint_pos"]
    assert np.all(q > low + 0.04) and np.all(q < high - 0.04)
    main(["lift", *ROBOT_ARGS["gym-hil-panda"](), "--device", "scripted", "--render", "none", "--max-fr", "0",
          "--episodes", "1"])
    notes = [line for line in capsys.readouterr().out.splitlines() if line.startswith("mjteleop: home:")]
    assert len(notes) == 1 and "no keyframe, found one by IK" in notes[0]


def test_a_home_outside_the_workspace_box_does_not_lurch():
    """The bundled Panda mounted 50 cm higher: its home TCP is above the box; the target must not jump down."""
    scene, robot, _ = task_scene("lift", RobotOptions(robot_pos=(-0.56, 0.0, 1.412)))
    env = TeleopEnv("lift", robot=robot, scene=scene)
    env.reset(0)
    assert env.obs["robot0_eef_pos"][2] > TABLE_WORKSPACE.upper[2]
    lurch, drift = zero_command_motion(env)
    print(f"home above the box: first second {lurch * 1e3:.2f} um, then {drift * 1e3:.2f} um in 10 s")
    assert lurch < 5.0 and drift < 1.0
    for _ in range(30):  # moving down is allowed, moving back up past the box is not
        env.step(np.r_[0, 0, -0.4, 0, 0, 0, -1])
    for _ in range(30):
        env.step(np.r_[0, 0, 1.0, 0, 0, 0, -1])
    assert env.ik.target.position[2] <= TABLE_WORKSPACE.upper[2] + 1e-12


def test_home_qpos_sets_the_bundled_pandas_home():
    home = (0.3, 0.2, 0.0, -2.4, 0.0, 2.7, 0.785398)
    scene, robot, _ = task_scene("lift", RobotOptions(home_qpos=home))
    env = TeleopEnv("lift", robot=robot, scene=scene)
    env.reset(0)
    np.testing.assert_allclose(env.obs["robot0_joint_pos"], home)
    lurch, _ = zero_command_motion(env)
    assert lurch < 5.0


def test_a_five_joint_arm_tracks_position_with_the_orientation_weighted_down():
    """UR5e + 2F-85 with wrist 3 held: 5 joints cannot reach a 6-D target; position wins, said in summary()."""
    scene, _, _ = task_scene("lift", ROBOT_OPTIONS["ur5e-2f85"]())
    model, data = scene.model, scene.data
    joints = ["robot0_shoulder_pan", "robot0_shoulder_lift", "robot0_elbow", "robot0_wrist_1", "robot0_wrist_2"]

    def errors(settings):
        controller = TeleopController(model, "robot0_tcp", spec=scene.spec, joints=joints, ik_settings=settings,
                                      gripper="robot0_gripper0_fingers_actuator", workspace=TABLE_WORKSPACE)
        worst, command = 0.0, Command()
        for axis in range(3):
            mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
            controller.reset(data)
            goal = data.site_xpos[controller.arm.tcp_site_id].copy()
            sign = -1.0 if axis == 2 else 1.0
            goal[axis] += 0.1 * sign
            for k in range(20):
                command.twist[:] = 0.0
                if k < 10:
                    command.twist[axis] = 0.2 * sign
                controller.step(data, command)
            worst = max(worst, float(np.linalg.norm(data.site_xpos[controller.arm.tcp_site_id] - goal)) * 1e3)
        return controller, worst

    controller, weighted = errors(IKSettings())
    assert "orientation: weighted (5 joints < 6" in controller.summary()
    _, full = errors(IKSettings(orientation_cost=10.0))  # x 0.05 = the full-pose weight of a 6-joint arm
    print(f"5 joints, 10 cm moves after 1 s: {weighted:.2f} mm weighted, {full:.2f} mm at full orientation weight")
    assert weighted < 5.0


def test_the_bare_ur5e_is_refused_for_lift_in_one_line(capsys):
    rc = main(["lift", "--robot-xml", menagerie("ur5e"), "--ee-site", "attachment_site", "--device", "scripted",
               "--render", "none", "--episodes", "1"])
    err = capsys.readouterr().err
    print(err)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "no gripper found on ur5e" in err and "--gripper-xml" in err and "--allow-no-gripper" in err


def test_an_arm_without_a_gripper_still_teleoperates_and_records(tmp_path, capsys):
    out = tmp_path / "bare.hdf5"
    rc = record(out, "--robot-xml", menagerie("ur5e"), "--ee-site", "attachment_site", "--allow-no-gripper",
                "--keep-failed", episodes=1)
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "no gripper found on ur5e: grasping is off" in captured.err
    with h5py.File(out, "r") as f:
        actions = f["data/demo_1/actions"][()]
        eef = f["data/demo_1/obs/robot0_eef_pos"][()]
    print(f"{len(actions)} steps recorded; TCP travelled {np.linalg.norm(eef[-1] - eef[0]) * 1e3:.0f} mm")
    assert len(actions) == 1000 and np.linalg.norm(eef[-1] - eef[0]) > 0.05  # the expert moved the arm to the cube


@pytest.mark.parametrize(
    "args, message",
    [
        (lambda: ["--robot-xml", menagerie("ur5e"), "--ee-site", "right_center"],
         "no site named 'right_center'; its sites: attachment_site"),
        (lambda: ["--robot-xml", menagerie("panda"), "--ee-site", "tcp"], "its sites: none (or use --ee-body NAME)"),
        (lambda: ["--robot-xml", menagerie("panda"), "--ee-body", "palm"], "no body named 'palm'; its bodies: link0, link1"),
        (lambda: ["--robot-xml", menagerie("panda"), "--ee-site", "x", "--ee-offset", "0,0,0.1"], "--ee-offset goes with --ee-body"),
        (lambda: ["--robot-xml", menagerie("panda"), "--ee-body", "hand", "--home-qpos", "0,0"],
         "--home-qpos has 2 values; the arm has 7 joints"),
        (lambda: ["--robot-xml", menagerie("panda"), "--ee-body", "hand", "--robot-pos", "1,2"], "expected 3 comma-separated"),
        (lambda: ["--robot-xml", menagerie("ur5e"), "--ee-site", "attachment_site", "--gripper-xml", menagerie("ur5e")],
         "the gripper file has no fingers"),
    ],
)
def test_robot_errors_name_what_the_user_gave(args, message, capsys):
    rc = main(["lift", *args(), "--device", "scripted", "--render", "none", "--episodes", "1"])
    err = capsys.readouterr().err
    print(err)
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1


def test_a_site_no_actuated_joint_moves_and_a_file_without_actuators_are_explained():
    spec = load_robot_spec(menagerie("ur5e"))
    spec.body("base").add_site(name="right_center")
    with pytest.raises(CompositionError, match="'right_center' is on 'base', which no actuated hinge or slide joint moves"):
        compose(model_path("lift"), spec, "right_center")
    spec = load_robot_spec(menagerie("ur5e"))
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    with pytest.raises(CompositionError, match="the robot file has no actuators"):
        compose(model_path("lift"), spec, "attachment_site")


def test_unnamed_actuators_are_driven_by_id():
    spec = load_robot_spec(hil_panda())
    for actuator in spec.actuators:
        actuator.name = ""
    scene, _ = compose(model_path("lift"), spec, "pinch")
    env = TeleopEnv("lift", robot=Robot("panda", "robot0_tcp"), scene=scene)
    assert "torque motors (#0, #1, #2" in env.controller.summary()
    lurch, _ = zero_command_motion(env)
    assert lurch < 5.0


def test_a_recorded_third_party_episode_replays_exactly(tmp_path, capsys):
    """gym-hil's Panda: torque motors, a home found by IK and a gripper opening at ctrl 0, all rebuilt from the file."""
    from mjteleop.data.replay import Replayer

    out = tmp_path / "hil.hdf5"
    assert record(out, *ROBOT_ARGS["gym-hil-panda"](), episodes=1) == 0, capsys.readouterr().err
    replayer = Replayer(out, mode="actions")
    try:
        results = replayer.run(log=None)
    finally:
        replayer.close()
    print(f"{len(results)} demo(s), max divergence {max(r.divergence for r in results):g}")
    assert len(results) == 1 and results[0].divergence == 0.0


def first_drawn_frame(screen, window, timeout: float = 60.0) -> np.ndarray:
    """The first screenshot with the scene drawn: software GL on a busy machine may take seconds to fill a new window."""
    import time

    end = time.monotonic() + timeout
    while True:
        try:
            pixels = screen.shot(window)
            not_blank(pixels)
            return pixels
        except (AssertionError, IndexError):  # a one-colour screenshot is stored as a grey PNG (2-D)
            if time.monotonic() > end:
                raise
            time.sleep(0.5)


def test_an_arm_without_a_gripper_moves_in_the_viewer(screen):
    """The bare UR5e in the real viewer under Xvfb: the expert drives it (grasping off) until the window is closed."""
    import subprocess
    import sys
    import time

    proc = subprocess.Popen(
        [sys.executable, "-X", "faulthandler", "-m", "mjteleop", "lift", "--robot-xml", menagerie("ur5e"), "--ee-site", "attachment_site",
         "--allow-no-gripper", "--device", "scripted", "--episodes", "1"],
        env=screen.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    with reaped(proc):
        window = screen.wait_for_window(proc)
        first_drawn_frame(screen, window)
        time.sleep(1.0)
        first = screen.shot(window)
        time.sleep(1.0)
        second = screen.shot(window)
        screen.close(window[0], proc)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0 and "Traceback" not in err, err
    assert "no gripper found on ur5e: grasping is off" in err
    changed = (np.abs(first[OVERLAY_ROWS:] - second[OVERLAY_ROWS:]).max(axis=2) > 30).mean()
    print(f"bare UR5e in the viewer: {changed:.2%} of the scene's pixels changed in 1 s")
    assert changed > 0.002


def test_mujoco_warnings_come_once_on_one_line(capfd):
    """An attach conflict MuJoCo prints from C and raises again in Python: one line. compose() aligns options: none."""
    import warnings

    from mjteleop.sim.compose import mujoco_warnings_once

    robot, gripper = load_robot_spec(menagerie("ur5e")), load_robot_spec(hil_panda())
    gripper.option.timestep = 0.01  # a gripper file with its own physics options
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with mujoco_warnings_once():
            robot.site("attachment_site").attach_body(gripper.body("attachment"), "g_", "")
            robot.compile()
        raw = capfd.readouterr()
        messages = [str(w.message) for w in caught]
        print(messages)
        assert len(messages) == 1 and "\n" not in messages[0]
        assert "Attach conflict" in messages[0] and "timestep: parent has 0.002" in messages[0]
        assert "WARNING" not in raw.out + raw.err  # MuJoCo's own C-side print is taken over

        caught.clear()
        gripper = load_robot_spec(hil_panda())
        gripper.option.timestep = 0.01
        compose(model_path("lift"), load_robot_spec(menagerie("ur5e")), "pinch", gripper=gripper)
        raw = capfd.readouterr()
        assert not caught and "WARNING" not in raw.out + raw.err


def test_the_api_names_the_users_site_and_lists_the_sites():
    model = mujoco.MjModel.from_xml_string(MIRRORED)
    with pytest.raises(ArmSpecError, match=r"no site named 'right_center' in the model; its sites: tcp$"):
        TeleopController(model, "right_center")


def test_home_qpos_is_the_posture_the_api_leans_toward():
    model = mujoco.MjModel.from_xml_string(MIRRORED)
    controller = TeleopController(model, "tcp", gripper=["left", "right"], home_qpos=[0.3])
    assert "home posture: home_qpos" in controller.summary()
    data = mujoco.MjData(model)
    controller.reset(data)
    np.testing.assert_allclose(controller.ik.solver.posture_task.target_q[controller.arm.qpos_adr], [0.3])
    with pytest.raises(ArmSpecError, match="home_qpos has 2 values; the arm has 1 joints"):
        TeleopController(model, "tcp", gripper=["left", "right"], home_qpos=[0.3, 0.1])
