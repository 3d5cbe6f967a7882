"""Command-line entry point: ``mjteleop lift|stack ...`` and the data and device commands.

Thin glue only: parse arguments, build the pieces from the package, run them, and turn every
:class:`~mjteleop.errors.MjteleopError` into one line on stderr with exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from mjteleop.errors import MjteleopError

if TYPE_CHECKING:
    from mjteleop.sim.robot import Robot
    from mjteleop.sim.scene import Scene

EXAMPLES = """examples:
  mjteleop lift --device xbox --out demos.hdf5          teleoperate Lift with an Xbox pad, record
  mjteleop stack --device keyboard                      Stack with the keyboard in the viewer
  mjteleop lift --device mouse                          drag the target in the viewer (Ctrl + right drag)
  mjteleop lift --device scripted --video lift.mp4 --episodes 1
                                                        one expert episode into a video, no window needed
  mjteleop lift --device scripted --render none --episodes 10 --max-fr 0
                                                        10 headless expert episodes, fast
in the viewer: F9 shows the device's controls; closing the window ends the session.
"""


class UsageError(MjteleopError):
    """The command line itself is wrong."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and lets main() return 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{message} (see {self.prog} --help)")


def _task_command(args: argparse.Namespace) -> int:
    from mjteleop.display import open_display, prepare_gl

    mode = args.render or ("offscreen" if args.video else "native")
    prepare_gl(mode)  # before MuJoCo is imported
    from mjteleop.devices import make_device
    from mjteleop.env import TeleopEnv
    from mjteleop.session import Session

    scene, robot = _robot(args)
    if args.device == "mouse":
        from mjteleop.display.drag_target import drag_target_scene

        if scene is not None:
            raise UsageError("--device mouse drives the bundled panda only; drop --robot/--robot-xml")
        env = TeleopEnv(args.task, scene=drag_target_scene(args.task))
    else:
        env = TeleopEnv(args.task, robot=robot, scene=scene)
    device = make_device(
        args.device,
        task=args.task,
        seed=args.seed,
        pos_sensitivity=args.pos_sensitivity,
        rot_sensitivity=args.rot_sensitivity,
        mapping=args.mapping,
    )
    display = None
    try:
        display = open_display(mode, env, device, camera=args.camera, video=args.video)
        for control, effect in device.bindings():
            print(f"  {control:<28} {effect}")
        session = Session(env, device, max_fr=args.max_fr, display=display)
        results = session.run(args.episodes, args.seed)
    finally:
        if display is not None:
            display.close()
        device.close()
    if results:
        rate = sum(r.success for r in results) / len(results)
        print(f"{len(results)} episodes, success rate {rate:.0%}")
    return 0


def _robot(args: argparse.Namespace) -> tuple[Scene | None, Robot]:
    """The scene and robot that --robot / --robot-xml / --ee-site ask for (None: the bundled scene)."""
    if args.robot is not None and args.robot_xml is not None:
        raise UsageError("give --robot or --robot-xml, not both")
    if args.ee_site is not None and args.robot_xml is None:
        raise UsageError("--ee-site goes with --robot-xml")
    from mjteleop.sim.compose import task_scene

    return task_scene(args.task, args.robot or "panda", args.robot_xml, args.ee_site)


def _add_task_parser(commands: argparse._SubParsersAction, task: str) -> None:
    from mjteleop.devices import DEVICES

    p = commands.add_parser(task, help=f"teleoperate robosuite's {task.capitalize()} task", epilog=EXAMPLES,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=_task_command, task=task)
    p.add_argument("--device", default="keyboard", choices=DEVICES, help="input device (default: keyboard)")
    p.add_argument("--render", default=None, choices=("native", "offscreen", "none"),
                   help="viewer window, offscreen video, or nothing (default: native; offscreen with --video)")
    p.add_argument("--camera", default=None, metavar="NAME",
                   help="camera to view from, e.g. agentview (default: free camera; offscreen: frontview)")
    p.add_argument("--video", default=None, metavar="OUT.mp4", help="write the offscreen rendering to this video")
    p.add_argument("--episodes", type=int, default=None, help="episodes to run (default: until quit)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode k uses seed + k")
    p.add_argument("--max-fr", type=float, default=20.0, help="control steps per second (default 20 = real time; 0 = as fast as possible)")
    p.add_argument("--pos-sensitivity", type=float, default=1.0, help="scale of translation input")
    p.add_argument("--rot-sensitivity", type=float, default=1.0, help="scale of rotation input")
    p.add_argument("--mapping", default=None, help="gamepad or keyboard mapping file (TOML or JSON)")
    # the names of mjteleop.sim.compose.ROBOTS (not imported here: MuJoCo loads after the GL choice)
    p.add_argument("--robot", default=None, choices=("panda", "menagerie-panda"),
                   help="panda (bundled, default) or menagerie-panda (MuJoCo Menagerie's, through robot_descriptions)")
    p.add_argument("--robot-xml", default=None, metavar="PATH", help="any MJCF arm, put in place of the Panda (with --ee-site)")
    p.add_argument("--ee-site", default=None, metavar="NAME", help="the end-effector site of the --robot-xml arm")


def _devices_command(args: argparse.Namespace) -> int:
    from mjteleop.devices.gamepad import list_controllers

    controllers = list_controllers()
    if not controllers:
        print("no game controllers or joysticks found")
    for info in controllers:
        print(info.line())
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (also used to render --help)."""
    parser = _Parser(
        prog="mjteleop",
        description="Teleoperate a MuJoCo Panda and record robosuite/robomimic-layout demonstrations.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True
    for task in ("lift", "stack"):
        _add_task_parser(commands, task)
    devices = commands.add_parser("devices", help="list connected game controllers as SDL sees them")
    devices.set_defaults(func=_devices_command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except MjteleopError as exc:
        print(f"mjteleop: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mjteleop: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
