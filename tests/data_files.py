"""Helpers for the demonstration-file tests: record through the real command line, fingerprint files."""

from __future__ import annotations

import contextlib
import hashlib
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

from mjteleop.cli import main

LIFT_LOW_DIM = {
    "robot0_eef_pos": 3,
    "robot0_eef_quat": 4,
    "robot0_gripper_qpos": 2,
    "robot0_gripper_qvel": 2,
    "robot0_joint_pos": 7,
    "robot0_joint_pos_cos": 7,
    "robot0_joint_pos_sin": 7,
    "robot0_joint_vel": 7,
    "cube_pos": 3,
    "cube_quat": 4,
    "gripper_to_cube_pos": 3,
    "object": 10,
}


def record(out: Path, *extra: str, task: str = "lift", episodes: int = 2, seed: int = 0) -> int:
    """Record scripted-expert episodes in this process through ``mjteleop <task> ... --out``."""
    return main([task, "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", str(episodes),
                 "--seed", str(seed), "--out", str(out), *extra])


def cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """Run ``python -m mjteleop`` in a real subprocess."""
    env = {**os.environ, "MUJOCO_GL": "egl"}
    return subprocess.run([sys.executable, "-m", "mjteleop", *args], check=False, capture_output=True, text=True, timeout=timeout,
                          env=env, cwd=Path(__file__).parent)


def fingerprint(path: Path) -> tuple[str, int]:
    """Content hash and modification time: both must survive a rejected command."""
    return hashlib.sha256(path.read_bytes()).hexdigest(), path.stat().st_mtime_ns


@contextlib.contextmanager
def tmpfs(folder: Path, megabytes: int) -> Iterator[Path]:
    """A real tmpfs of ``megabytes`` mounted at ``folder`` (made here) for a full-disk test; CI runs as root, and
    failing to mount fails the test."""
    import pytest

    folder.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={megabytes}m", "tmpfs", str(folder)], capture_output=True,
                          text=True)
    if proc.returncode != 0:
        pytest.fail(f"cannot mount a tmpfs (needs root): {proc.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=True)
