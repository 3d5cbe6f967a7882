"""Images a robosuite user can mix with theirs: robosuite 1.5.2's cameras, and our renders next to robosuite's own.

In the ROBOSUITE side environment (robosuite 1.5.2 on mujoco 3.9.0): the cameras of robosuite.make("Lift"/"Stack",
robots="Panda") against the bundled scenes'; then demos recorded here with cameras in both looks (builtin: MuJoCo's
own textures; robosuite: robosuite's meshes and textures from the side environment's robosuite folder), three of
their states set on robosuite's own model and rendered by robosuite (tests/side_scripts/robosuite_render.py), and
the two images compared pixel by pixel and by the cubes' segmentation masks.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import mujoco
import numpy as np
import pytest
from data_files import record
from side_env import ROBOSUITE

from mjteleop.cli import main
from mjteleop.data.info import info_table
from mjteleop.data.layout import read_demo
from mjteleop.data.replay import controller_settings, rebuild_env
from mjteleop.sim.bundled import bundled_scene
from mjteleop.sim.looks import LOOKS, ROBOSUITE as ROBOSUITE_LOOK, look_of

SCRIPTS = Path(__file__).parent / "side_scripts"
SIDE_ENV = {"MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin"}
TASKS = {"lift": "Lift", "stack": "Stack"}
CUBES = {"lift": ("cube",), "stack": ("cubeA", "cubeB")}
CAMERAS = ("agentview", "frontview", "robot0_eye_in_hand")
SIZE = 128
# Stack is recorded in robosuite's flipped image convention, Lift upright: both must come out the same.
CONVENTIONS = {"lift": "upright", "stack": "opengl"}
MAX_MEAN_DIFF = {"builtin": 25.0, "robosuite": 8.0}  # of 255, per image
MIN_IOU = 0.9
CAMERA_TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def assets() -> Path:
    """robosuite's models/assets folder inside the side environment (no robosuite in this one)."""
    proc = ROBOSUITE.run(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
    folder = Path(proc.stdout.strip()) / "robosuite" / "models" / "assets"
    assert folder.is_dir(), proc.stderr
    return folder


def _side(args: list[str], cwd: Path) -> str:
    proc = ROBOSUITE.run(args, cwd=cwd, env=SIDE_ENV, timeout=600)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stdout[-2000:] + proc.stderr[-4000:]
    return proc.stdout


def _our_cameras(model: mujoco.MjModel) -> dict[str, dict]:
    return {model.camera(i).name: {"body": model.body(model.cam_bodyid[i]).name, "pos": model.cam_pos[i].tolist(),
                                   "quat": model.cam_quat[i].tolist(), "fovy": float(model.cam_fovy[i]),
                                   "mode": int(model.cam_mode[i])} for i in range(model.ncam)}


@pytest.mark.parametrize("look", LOOKS)
@pytest.mark.parametrize("task", TASKS)
def test_cameras_equal_robosuites(assets, tmp_path, task, look):
    theirs = json.loads(_side([str(SCRIPTS / "robosuite_cameras.py"), TASKS[task]], tmp_path).strip().splitlines()[-1])
    ours = _our_cameras(bundled_scene(task, look, assets).model)
    assert list(ours) == list(theirs)  # names, and in robosuite's order (camera ids)
    worst = 0.0
    for name, camera in theirs.items():
        assert ours[name]["body"] == camera["body"] and ours[name]["mode"] == camera["mode"], (name, ours[name], camera)
        for key in ("pos", "quat", "fovy"):
            worst = max(worst, float(np.max(np.abs(np.subtract(ours[name][key], camera[key])))))
    print(f"{task} ({look} look): {len(ours)} cameras, max |ours - robosuite's| over pos, quat, fovy: {worst:.1e}")
    assert worst <= CAMERA_TOLERANCE


@pytest.fixture(scope="module")
def recorded(assets, tmp_path_factory) -> dict[tuple[str, str], Path]:
    """One scripted demo per task and look, with 128 px images of the three cameras."""
    files = {}
    for look in LOOKS:
        for task in TASKS:
            path = tmp_path_factory.mktemp(f"{task}_{look}") / "demo.hdf5"
            assert record(path, "--cameras", ",".join(CAMERAS), "--image-size", str(SIZE), "--look", look,
                          "--assets", str(assets), "--image-convention", CONVENTIONS[task], task=task, episodes=1) == 0
            files[task, look] = path
    return files


def _ours(path: Path, task: str) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray, list]:
    """Three states of the file's demo, its images of them (upright) and the cubes' masks in our model."""
    with h5py.File(path) as f:
        demo = read_demo(f, "demo_1")
        states = f["data/demo_1/states"][()]
        picks = [0, len(states) // 2, len(states) - 1]
        images = {c: f[f"data/demo_1/obs/{c}_image"][picks] for c in CAMERAS}
        if CONVENTIONS[task] == "opengl":
            images = {c: frames[:, ::-1] for c, frames in images.items()}
        env = rebuild_env(controller_settings(f, demo), demo.scene, str(path))
    env.reset_to(demo.task_params)
    model, data = env.model, env.data
    renderer = mujoco.Renderer(model, SIZE, SIZE)
    renderer.enable_segmentation_rendering()
    masks: dict[str, list[np.ndarray]] = {}
    for state in states[picks]:
        data.qpos[:] = state[1 : 1 + model.nq]
        mujoco.mj_forward(model, data)
        for camera in CAMERAS:
            renderer.update_scene(data, camera=camera)
            segmentation = renderer.render()
            for cube in CUBES[task]:
                geom = model.geom(f"{cube}_g0_vis").id
                hit = (segmentation[..., 0] == geom) & (segmentation[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
                masks.setdefault(f"{camera}_mask_{cube}", []).append(hit)
    renderer.close()
    half = np.asarray(demo.task_params.get("cube_half_size", [0.0, 0.0, 0.0]))
    return images, {k: np.stack(v) for k, v in masks.items()}, states[picks], [look_of(model), half]


@pytest.mark.parametrize("look", LOOKS)
@pytest.mark.parametrize("task", TASKS)
def test_our_images_are_robosuites_own_renders(recorded, tmp_path, task, look):
    images, masks, states, (made_by, half) = _ours(recorded[task, look], task)
    assert made_by == look
    given = tmp_path / "states.npz"
    np.savez(given, states=states, cameras=np.array(CAMERAS), size=SIZE, cube_half_size=half)
    _side([str(SCRIPTS / "robosuite_render.py"), TASKS[task], str(given), str(tmp_path / "theirs.npz")], tmp_path)
    theirs = np.load(tmp_path / "theirs.npz")
    failures = []
    for camera in CAMERAS:
        diffs = [float(np.mean(np.abs(ours.astype(int) - other.astype(int))))
                 for ours, other in zip(images[camera], theirs[f"{camera}_rgb"], strict=True)]
        ious = {}
        for cube in CUBES[task]:
            a, b = masks[f"{camera}_mask_{cube}"], theirs[f"{camera}_mask_{cube}"]
            union = int(np.sum(a | b))
            ious[cube] = float(np.sum(a & b) / union) if union else 1.0
        print(f"{task} {look} look, {camera}: mean |ours - robosuite's| per state {[round(d, 2) for d in diffs]} of 255 "
              f"(limit {MAX_MEAN_DIFF[look]}); cube mask IoU {ious} ({int(np.sum(masks[f'{camera}_mask_{CUBES[task][0]}']))} px)")
        if max(diffs) > MAX_MEAN_DIFF[look] or min(ious.values()) < MIN_IOU:
            failures.append(camera)
    assert failures == []


def test_recorded_file_says_which_look_made_the_images(recorded):
    for (task, look), path in recorded.items():
        with h5py.File(path) as f:
            assert json.loads(f["data"].attrs["mjteleop"])["look"] == look, (task, look)
    assert ROBOSUITE_LOOK in {look for _, look in recorded}


@pytest.mark.parametrize("task", TASKS)
def test_both_looks_simulate_bit_for_bit_the_same(assets, task):
    actions = np.random.default_rng(7).uniform(-1, 1, size=(60, 7))
    states = []
    for look in LOOKS:
        from mjteleop.env import TeleopEnv

        env = TeleopEnv(task, scene=bundled_scene(task, look, assets))
        env.reset(seed=3)
        for action in actions:
            env.step(action)
        states.append(env.snapshot().physics)
    print(f"{task}: |builtin - robosuite look| after {len(actions)} random steps: {np.max(np.abs(states[0] - states[1]))}")
    assert np.array_equal(states[0], states[1])


@pytest.mark.parametrize(("source", "target"), [("builtin", "robosuite"), ("robosuite", "builtin")])
def test_export_images_in_the_other_look_equals_recording_in_it(recorded, assets, tmp_path, source, target):
    """Same seed, same physics: re-rendering one look's file in the other look gives the other file's images."""
    copy = tmp_path / "demo.hdf5"
    copy.write_bytes(recorded["lift", source].read_bytes())
    assert main(["export-images", str(copy), "--cameras", ",".join(CAMERAS), "--image-size", str(SIZE),
                 "--look", target, "--assets", str(assets)]) == 0
    with h5py.File(copy) as mine, h5py.File(recorded["lift", target]) as theirs:
        assert json.loads(mine["data"].attrs["mjteleop"])["look"] == target
        worst = max(int(np.max(np.abs(mine[f"data/demo_1/obs/{c}_image"][()].astype(int)
                                      - theirs[f"data/demo_1/obs/{c}_image"][()].astype(int)))) for c in CAMERAS)
    print(f"lift, {source} file exported --look {target}: max pixel difference to the {target} recording {worst}")
    assert worst <= 1
    assert f"images in the {target} look" in info_table(copy).splitlines()[0]


def test_look_robosuite_without_assets_says_so_in_one_line(tmp_path, capsys):
    assert main(["lift", "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", "1",
                 "--look", "robosuite", "--assets", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not robosuite's models/assets folder" in err and "builtin look" in err, err


def test_export_lerobot_look_renders_every_episode_in_that_look(recorded, assets):
    """export-lerobot --look: the camera streams it hands LeRobot's writer (LeRobot itself is not needed for this)."""
    from mjteleop.data.export_lerobot import _episodes

    _, count, episodes = _episodes(recorded["lift", "builtin"], CAMERAS, SIZE, 1, "robosuite", assets)
    (episode,) = list(episodes)
    with h5py.File(recorded["lift", "robosuite"]) as theirs:
        worst = max(int(np.max(np.abs(episode.images[c].astype(int) - theirs[f"data/demo_1/obs/{c}_image"][()].astype(int))))
                    for c in CAMERAS)
    print(f"export-lerobot --look robosuite of the builtin Lift file: max pixel difference to the robosuite recording {worst}")
    assert count == 1 and worst <= 1
