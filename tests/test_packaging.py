"""The installed package: console script, bundled models found from the wheel, light import."""

import importlib.metadata
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _installed_files() -> list[str]:
    files = importlib.metadata.files("mjteleop") or []
    return [str(f) for f in files]


def test_wheel_ships_the_models():
    files = _installed_files()
    if not any(f.startswith("mjteleop/") and f.endswith(".py") for f in files):
        pytest.skip("mjteleop is installed in editable mode: the wheel's contents are not on disk")
    for name in ("panda.xml", "panda_gripper.xml", "lift.xml", "stack.xml", "scene_common.xml"):
        assert f"mjteleop/models/{name}" in files


def test_installed_package_finds_and_loads_its_models(tmp_path):
    """From another folder, the package finds its models wherever it is installed."""
    code = (
        "import json, mujoco; from mjteleop.sim.assets import models_dir; from mjteleop.sim.bundled import bundled_scene; "
        "m = bundled_scene('lift').model; "
        "print(json.dumps({'dir': str(models_dir()), 'nq': m.nq}))"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    info = json.loads(out.stdout)
    assert info["nq"] == 16  # arm 7, fingers 2 (from panda_gripper.xml), cube 7
    assert Path(info["dir"]).is_dir()


def test_console_script_is_declared():
    scripts = [ep for ep in importlib.metadata.entry_points(group="console_scripts") if ep.name == "mjteleop"]
    assert scripts and scripts[0].value == "mjteleop.cli:main"


def test_import_mjteleop_pulls_in_no_device_or_display_library():
    code = "import sys, mjteleop; print(','.join(m for m in ('pygame', 'cv2', 'hid', 'pynput', 'imageio') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
