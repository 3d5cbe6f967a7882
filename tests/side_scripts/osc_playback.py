"""Runs robosuite 1.5.2's playback_demonstrations_from_hdf5.py, unmodified, on FOLDER/demo.hdf5 and reports where
each demo ended (side environment; its on-screen viewer needs a display, e.g. Xvfb).

The script's own code runs as it is (runpy, its own argv, e.g. --use-actions). Two things are observed, not changed:
robosuite.make returns the script's env to this harness as well, and random.choice, with which the script picks the
next episode at the top of its endless loop, hands out the demos in order, once each; its next call is where the
previous episode has ended, so the harness reads that env there: the grip site (mj_kinematics on a scratch copy of
qpos) and env._check_success(). After the last demo it prints one JSON line and exits:
{"demos": {name: {"final_grip": [x, y, z], "success": bool, "steps": int}}, "order": [...]}; the script's own
"playback diverged by" warnings are in its output above that line.

Usage: python osc_playback.py FOLDER [--use-actions]
"""

import json
import os
import random
import runpy
import sys
from pathlib import Path

import robosuite
from osc_common import grip_site

SCRIPT = Path(robosuite.__file__).parent / "scripts" / "playback_demonstrations_from_hdf5.py"


class Observer:
    """Sees the script's env and its episode choices."""

    def __init__(self) -> None:
        self.env = None
        self.order: list[str] = []
        self.report: dict[str, dict] = {}
        self._make, self._choice = robosuite.make, random.choice

    def make(self, *args, **kwargs):
        self.env = self._make(*args, **kwargs)
        return self.env

    def choice(self, seq):
        names = list(seq)
        if not names or not all(isinstance(n, str) and n.startswith("demo") for n in names):
            return self._choice(seq)
        if self.order:  # the previous episode has played to its end
            self.report[self.order[-1]] = {"final_grip": grip_site(self.env), "success": bool(self.env._check_success()),
                                           "steps": int(self.env.timestep)}
        remaining = sorted((n for n in names if n not in self.order), key=lambda n: int(n.split("_")[-1]))
        if not remaining:
            print(json.dumps({"demos": self.report, "order": self.order}), flush=True)
            sys.stderr.flush()
            os._exit(0)  # the script loops forever and its viewer thread would keep the process alive
        self.order.append(remaining[0])
        return remaining[0]


def main(folder: str, extra: list[str]) -> None:
    observer = Observer()
    robosuite.make, random.choice = observer.make, observer.choice
    sys.argv = [str(SCRIPT), "--folder", folder, *extra]
    runpy.run_path(str(SCRIPT), run_name="__main__")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
