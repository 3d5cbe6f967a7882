"""The bundled Panda and the Lift/Stack scenes: kinematics, limits, masses, geom groups, self-containment."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjteleop.sim.assets import model_path, models_dir
from mjteleop.sim.bundled import bundled_scene

MODELS = Path(__file__).resolve().parent.parent / "models"

# Franka's modified DH parameters (a, d, alpha) per joint, facts section 9.
DH = [(0, 0.333, 0), (0, 0, -np.pi / 2), (0, 0.316, np.pi / 2), (0.0825, 0, np.pi / 2),
      (-0.0825, 0.384, -np.pi / 2), (0, 0, np.pi / 2), (0.088, 0, np.pi / 2)]
LIMITS = [(-2.8973, 2.8973), (-1.7628, 1.7628), (-2.8973, 2.8973), (-3.0718, -0.0698),
          (-2.8973, 2.8973), (-0.0175, 3.7525), (-2.8973, 2.8973)]
MASSES = [4.97, 0.646, 3.23, 3.59, 1.23, 1.67, 0.736]
TORQUES = [87, 87, 87, 87, 12, 12, 12]


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def _tr(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


# robosuite's flange (right_hand): 0.1065 past link7, turned by its quaternion (0.924, 0, 0, -0.383) about z;
# its grip site: 0.097 further along the flange's z (robosuite's panda_gripper.xml).
FLANGE_D = 0.1065
FLANGE_ANGLE = -2 * np.arctan2(0.383, 0.924)
GRIP_D = 0.097


def dh_flange(q):
    """robosuite's right_hand pose from Franka's published DH table and robosuite's flange offset."""
    t = np.eye(4)
    for (a, d, alpha), qi in zip(DH, q):
        t = t @ _rx(alpha) @ _tr(a, 0, 0) @ _rz(qi) @ _tr(0, 0, d)
    return t @ _tr(0, 0, FLANGE_D) @ _rz(FLANGE_ANGLE)


@pytest.fixture(scope="module")
def panda():
    return mujoco.MjModel.from_xml_path(str(MODELS / "panda.xml"))


@pytest.fixture(scope="module")
def gripper():
    return mujoco.MjModel.from_xml_path(str(MODELS / "panda_gripper.xml"))


@pytest.fixture(scope="module")
def lift_scene():
    return bundled_scene("lift")


def test_forward_kinematics_match_the_dh_table(panda):
    data = mujoco.MjData(panda)
    hand = panda.body("right_hand").id
    rng = np.random.default_rng(0)
    worst_pos = worst_rot = 0.0
    for _ in range(200):
        q = rng.uniform(*np.array(LIMITS).T)
        data.qpos[:7] = q
        mujoco.mj_kinematics(panda, data)
        expected = dh_flange(q)
        worst_pos = max(worst_pos, np.abs(data.xpos[hand] - expected[:3, 3]).max())
        worst_rot = max(worst_rot, np.abs(data.xmat[hand].reshape(3, 3) - expected[:3, :3]).max())
    assert worst_pos < 1e-9 and worst_rot < 1e-9, (worst_pos, worst_rot)


def test_grip_site_is_robosuites_97_mm_past_the_flange(lift_scene):
    """The IK's end effector and robot0_eef_pos: robosuite's gripper0_right_grip_site, 0.2035 m past link7."""
    model, data = lift_scene.model, mujoco.MjData(lift_scene.model)
    rng = np.random.default_rng(1)
    site, hand, link7 = (model.site("gripper0_right_grip_site").id, model.body("robot0_right_hand").id,
                         model.body("robot0_link7").id)
    for _ in range(20):
        data.qpos[:7] = rng.uniform(*np.array(LIMITS).T)
        mujoco.mj_kinematics(model, data)
        z = data.xmat[hand].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(data.site_xpos[site], data.xpos[hand] + GRIP_D * z, atol=1e-9)
        z7 = data.xmat[link7].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(data.site_xpos[site], data.xpos[link7] + (FLANGE_D + GRIP_D) * z7, atol=1e-9)


def test_limits_masses_and_actuators(panda, gripper):
    for i in range(7):
        joint = panda.joint(f"joint{i + 1}")
        np.testing.assert_allclose(joint.range, LIMITS[i])
        np.testing.assert_allclose(panda.body(f"link{i + 1}").mass, MASSES[i])
        act = panda.actuator(f"torq_j{i + 1}")  # robosuite's name: its OSC writes joint torques here
        np.testing.assert_allclose(act.ctrlrange, [-TORQUES[i], TORQUES[i]])
        assert act.biastype == mujoco.mjtBias.mjBIAS_NONE and act.gainprm[0] == 1.0 and act.gear[0] == 1.0  # ctrl = torque
        assert panda.body_gravcomp[panda.body(f"link{i + 1}").id] == 0.0  # the controllers compensate gravity
    np.testing.assert_allclose(gripper.body("right_gripper").mass, 0.73)
    # robosuite's finger joints: joint1 opens towards +0.04, joint2 towards -0.04, and so do their actuators
    np.testing.assert_allclose(gripper.joint("finger_joint1").range, [0, 0.04])
    np.testing.assert_allclose(gripper.joint("finger_joint2").range, [-0.04, 0])
    np.testing.assert_allclose(gripper.actuator("gripper_finger_joint1").ctrlrange, [0, 0.04])
    np.testing.assert_allclose(gripper.actuator("gripper_finger_joint2").ctrlrange, [-0.04, 0])
    assert gripper.eq("finger_coupling").type == mujoco.mjtEq.mjEQ_JOINT
    # Each inertia is positive definite and obeys the triangle inequality (a physical body).
    for model in (panda, gripper):
        for body in range(1, model.nbody):
            i = model.body_inertia[body]
            if model.body_mass[body] == 0:
                continue
            assert np.all(i > 0) and i[0] + i[1] >= i[2] and i[1] + i[2] >= i[0] and i[0] + i[2] >= i[1]


def test_grip_site_between_the_pads_and_fingers_open_symmetrically(lift_scene):
    model = lift_scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_kinematics(model, data)
    site = data.site_xpos[model.site("gripper0_right_grip_site").id]
    pads = [data.geom_xpos[model.geom(f"gripper0_right_finger{k}_pad_collision").id] for k in (1, 2)]
    np.testing.assert_allclose((pads[0] + pads[1]) / 2, site, atol=1e-9)
    # open at home: the pads 2 x (0.04 + 0.002) apart along the fingers' axis
    assert np.linalg.norm(pads[0] - pads[1]) == pytest.approx(2 * 0.042, abs=1e-9)
    friction = [model.geom_friction[model.geom(f"gripper0_right_finger{k}_pad_collision").id][0] for k in (1, 2)]
    assert min(friction) >= 1.5


@pytest.mark.parametrize("name", ["lift", "stack"])
def test_visual_geoms_in_group_1_and_collision_geoms_in_group_0(name):
    """As robosuite's models: its renderers hide group 0, so everything seen is in group 1."""
    model = bundled_scene(name).model
    colliding = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    visible = [g for g in range(model.ngeom) if model.geom_rgba[g, 3] > 0 or model.geom_matid[g] >= 0]
    for g in colliding:
        if model.geom(g).name != "floor":  # a plane both collides and is seen, as robosuite's floor
            assert model.geom_group[g] == 0 and model.geom_rgba[g, 3] == 0, model.geom(g).name
    for g in visible:
        assert model.geom_group[g] == 1, model.geom(g).name
    for g in set(visible) - set(colliding):
        assert not (model.geom_contype[g] or model.geom_conaffinity[g])
    # every collision geom of the robot and the objects has a visual twin: ~ as many seen as colliding
    names = {model.geom(g).name for g in visible}
    for expected in ("robot0_link1_visual", "gripper0_right_hand_visual", "gripper0_right_finger1_visual",
                     "table_visual", "fixed_mount0_pedestal_vis"):
        assert expected in names


@pytest.mark.parametrize("name", ["lift", "stack"])
def test_scene_loads_with_plain_mujoco_from_a_relative_path(name, monkeypatch):
    """The scene file alone (the arm without its gripper) compiles with plain MuJoCo."""
    monkeypatch.chdir(MODELS.parent)
    model = mujoco.MjModel.from_xml_path(f"models/{name}.xml")
    cameras = {model.camera(i).name for i in range(model.ncam)}
    assert {"agentview", "frontview", "birdview", "sideview", "robot0_eye_in_hand"} <= cameras
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.xpos[model.body("robot0_link0").id], [-0.56, 0, 0.912])
    table = model.geom("table_collision")
    np.testing.assert_allclose(table.size[:2], [0.4, 0.4])
    top = data.geom_xpos[table.id][2] + table.size[2]
    assert top == pytest.approx(0.8)


@pytest.mark.parametrize("name", ["lift", "stack"])
def test_compiled_scene_xml_is_self_contained(name):
    xml = bundled_scene(name).to_xml()
    assert "file=" not in xml and "<include" not in xml
    mujoco.MjModel.from_xml_string(xml)  # compiles with nothing else on disk


def test_models_dir_holds_the_bundled_files():
    assert (models_dir() / "panda.xml").is_file() and (models_dir() / "panda_gripper.xml").is_file()
    assert model_path("lift").is_file() and model_path("stack").is_file()


@pytest.mark.parametrize("name", ["lift", "stack"])
def test_gravity_torques_alone_hold_the_arm(name):
    """What robosuite's OSC adds to its torques (qfrc_bias) holds the arm: the model does not compensate
    gravity a second time. The home pose drifts well under 1 mm in 10 s of physics."""
    model = bundled_scene(name).model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    site = model.site("gripper0_right_grip_site").id
    arm = [model.actuator(f"robot0_torq_j{k}").id for k in range(1, 8)]
    dofs = [model.joint(f"robot0_joint{k}").dofadr[0] for k in range(1, 8)]
    start = data.site_xpos[site].copy()
    for _ in range(5000):
        mujoco.mj_step1(model, data)
        data.ctrl[arm] = data.qfrc_bias[dofs]
        mujoco.mj_step2(model, data)
    mujoco.mj_kinematics(model, data)
    drift = np.linalg.norm(data.site_xpos[site] - start)
    print(f"{name}: grip site drift under gravity torques alone: {drift * 1e3:.3f} mm in 10 s")
    assert drift < 1e-3
