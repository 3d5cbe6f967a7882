"""The examples/ scripts run as a user would run them (headless here; the viewer one also in a real window)."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).parent.parent
EXAMPLES = ROOT / "examples"
TORQUE_ARM = Path(__file__).parent / "models" / "torque_arm.xml"


def example(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("model", [None, TORQUE_ARM], ids=["bundled-panda", "torque-arm"])
def test_own_loop_example_traces_its_circle(model):
    argv = ["--no-viewer", "--seconds", "4"] + ([] if model is None else ["--model", str(model), "--site", "tcp"])
    lag = example("embed_native_viewer").main(argv)
    print(f"largest lag behind the moving target: {lag * 1e3:.1f} mm")
    assert lag < 0.015  # the target moves at 7.9 cm/s


def test_own_loop_example_in_a_real_viewer_window(tmp_path):
    """Under Xvfb, in a subprocess with a timeout (a closed viewer once left the process running)."""
    if not Path("/usr/bin/xvfb-run").exists():
        pytest.skip("xvfb-run is not installed (CI installs xvfb)")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    script = EXAMPLES / "embed_native_viewer.py"
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", sys.executable, str(script), "--seconds", "1"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    print(done.stdout, done.stderr)
    assert done.returncode == 0
    assert "largest end-effector lag" in done.stdout


def test_gamepad_example_moves_the_arm_with_a_virtual_pad():
    from virtual_gamepad import VirtualGamepad

    with VirtualGamepad() as pad:
        pad.set_axis("lefty", -32767)  # stick forward: +x
        travel = example("gamepad_own_model").main(["--no-viewer", "--seconds", "1", "--model", str(TORQUE_ARM),
                                                    "--site", "tcp"])
    print(f"end effector went {travel * 1e3:.0f} mm in 1 s with the stick held forward")
    assert travel > 0.1


def test_custom_scene_example_records_robosuite_layout(tmp_path):
    pytest.importorskip("mjteleop.data.recorder")
    out = tmp_path / "cluttered.hdf5"
    kept = example("collect_custom_scene").main(["--out", str(out), "--episodes", "2"])
    assert kept == 2
    with h5py.File(out, "r") as f:
        demo = f["data/demo_1"]
        assert "obstacle_left" in demo.attrs["model_file"]
        assert demo["actions"].shape[1] == 7 and np.all(np.abs(demo["actions"][:]) <= 1.0)
        assert demo["states"].shape[0] == demo["actions"].shape[0] == demo.attrs["num_samples"]
