"""The bundled Panda and the Lift/Stack scenes: kinematics, limits, masses, self-containment."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjteleop.sim.assets import model_path, models_dir
from mjteleop.sim.scene import Scene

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


def dh_tcp(q):
    """TCP pose from the published DH table: flange d = 0.107, hand -pi/4, TCP 0.1034 further."""
    t = np.eye(4)
    for (a, d, alpha), qi in zip(DH, q):
        t = t @ _rx(alpha) @ _tr(a, 0, 0) @ _rz(qi) @ _tr(0, 0, d)
    return t @ _tr(0, 0, 0.107) @ _rz(-np.pi / 4) @ _tr(0, 0, 0.1034)


@pytest.fixture(scope="module")
def panda():
    return mujoco.MjModel.from_xml_path(str(MODELS / "panda.xml"))


def test_forward_kinematics_match_the_dh_table(panda):
    data = mujoco.MjData(panda)
    tcp = panda.site("tcp").id
    rng = np.random.default_rng(0)
    worst_pos = worst_rot = 0.0
    for _ in range(200):
        q = rng.uniform(*np.array(LIMITS).T)
        data.qpos[:7] = q
        mujoco.mj_kinematics(panda, data)
        expected = dh_tcp(q)
        worst_pos = max(worst_pos, np.abs(data.site_xpos[tcp] - expected[:3, 3]).max())
        worst_rot = max(worst_rot, np.abs(data.site_xmat[tcp].reshape(3, 3) - expected[:3, :3]).max())
    assert worst_pos < 1e-9 and worst_rot < 1e-9, (worst_pos, worst_rot)


def test_limits_masses_and_actuators(panda):
    for i in range(7):
        joint = panda.joint(f"joint{i + 1}")
        np.testing.assert_allclose(joint.range, LIMITS[i])
        np.testing.assert_allclose(panda.body(f"link{i + 1}").mass, MASSES[i])
        act = panda.actuator(f"actuator{i + 1}")
        np.testing.assert_allclose(act.forcerange, [-TORQUES[i], TORQUES[i]])
        np.testing.assert_allclose(act.ctrlrange, LIMITS[i])
        assert act.biastype == mujoco.mjtBias.mjBIAS_AFFINE  # position servo: force = kp (ctrl - q) - kv qdot
        assert panda.body_gravcomp[panda.body(f"link{i + 1}").id] == 1.0
    np.testing.assert_allclose(panda.body("hand").mass, 0.73)
    for finger in ("finger_joint1", "finger_joint2"):
        np.testing.assert_allclose(panda.joint(finger).range, [0, 0.04])
    assert panda.eq("finger_coupling").type == mujoco.mjtEq.mjEQ_JOINT
    # Each inertia is positive definite and obeys the triangle inequality (a physical body).
    for body in range(1, panda.nbody):
        i = panda.body_inertia[body]
        assert np.all(i > 0) and i[0] + i[1] >= i[2] and i[1] + i[2] >= i[0] and i[0] + i[2] >= i[1]


def test_tcp_at_fingertip_centre_and_pads_grip(panda):
    data = mujoco.MjData(panda)
    mujoco.mj_kinematics(panda, data)
    tcp = data.site_xpos[panda.site("tcp").id]
    pads = [data.geom_xpos[panda.geom(name).id] for name in ("left_pad", "right_pad")]
    np.testing.assert_allclose((pads[0] + pads[1]) / 2, tcp, atol=1e-9)
    assert min(panda.geom_friction[panda.geom("left_pad").id][0], panda.geom_friction[panda.geom("right_pad").id][0]) >= 1.5


@pytest.mark.parametrize("name", ["lift", "stack"])
def test_scene_loads_with_plain_mujoco_from_a_relative_path(name, monkeypatch):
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
    xml = Scene.from_file(model_path(name)).to_xml()
    assert "file=" not in xml and "<include" not in xml
    mujoco.MjModel.from_xml_string(xml)  # compiles with nothing else on disk


def test_models_dir_holds_the_bundled_files():
    assert (models_dir() / "panda.xml").is_file()
    assert model_path("lift").is_file() and model_path("stack").is_file()


@pytest.mark.parametrize("name", ["lift", "stack"])
def test_arm_holds_still_under_zero_command(name):
    """Gravity compensation plus servos: the home pose drifts well under 1 mm in 10 s of physics."""
    model = mujoco.MjModel.from_xml_path(str(MODELS / f"{name}.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    tcp = model.site("robot0_tcp").id
    start = data.site_xpos[tcp].copy()
    for _ in range(5000):
        mujoco.mj_step(model, data)
    mujoco.mj_kinematics(model, data)
    assert np.linalg.norm(data.site_xpos[tcp] - start) < 1e-3
