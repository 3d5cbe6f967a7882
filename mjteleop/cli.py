"""Command-line entry point: ``mjteleop lift|stack ...`` and the data and device commands.

Thin glue only: parse arguments, build the pieces from the package, run them, and turn every
:class:`~mjteleop.errors.MjteleopError` into one line on stderr with exit code 2.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

from mjteleop.errors import MjteleopError

if TYPE_CHECKING:
    from mjteleop.sim.robot import Robot
    from mjteleop.sim.scene import Scene
    from mjteleop.data.recorder import HDF5Recorder
    from mjteleop.env import TeleopEnv

IMAGE_CONVENTIONS = ("upright", "opengl")  # mjteleop.data.layout's, named here so --help imports no HDF5 code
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
    prepare_gl("offscreen" if args.cameras else mode)  # before MuJoCo is imported; camera observations render offscreen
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
        camera_id=args.camera_id,
        marker_video=args.marker_video,
        marker_calibration=args.marker_calibration,
        plot=args.plot,
    )
    recorder = display = None
    try:
        recorder = _recorder(args, env)
        display = open_display(mode, env, device, camera=args.camera, video=args.video)
        for control, effect in device.bindings():
            print(f"  {control:<28} {effect}")
        session = Session(env, device, max_fr=args.max_fr, recorder=recorder, display=display)
        results = session.run(args.episodes, args.seed)
    finally:
        if display is not None:
            display.close()
        device.close()
        if recorder is not None:
            recorder.close()
            print(f"{recorder.kept} episodes written to {recorder.path}")
    if results:
        rate = sum(r.success for r in results) / len(results)
        print(f"{len(results)} episodes, success rate {rate:.0%}")
    return 0


def _recorder(args: argparse.Namespace, env: TeleopEnv) -> HDF5Recorder | None:
    """The demonstration recorder the --out flags ask for."""
    if args.out is None:
        if args.cameras or args.keep_failed or args.overwrite:
            raise UsageError("--cameras, --keep-failed and --overwrite need --out FILE.hdf5")
        return None
    from mjteleop.data.images import parse_cameras
    from mjteleop.data.recorder import HDF5Recorder

    cameras = parse_cameras(args.cameras) if args.cameras else ()
    return HDF5Recorder(args.out, env, device=args.device, keep_failed=args.keep_failed, overwrite=args.overwrite,
                        cameras=cameras, image_size=args.image_size, image_convention=args.image_convention)


def _positive_int(text: str) -> int:
    """argparse type: an integer of at least 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, not {text!r}")
    return value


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
    p.add_argument("--camera-id", type=int, default=0, metavar="N", help="marker device: webcam index (default 0)")
    p.add_argument("--marker-video", default=None, metavar="FILE", help="marker device: read frames from a video file")
    p.add_argument("--marker-calibration", default=None, metavar="FILE.toml", help="marker device: camera intrinsics and marker layout")
    p.add_argument("--plot", action="store_true", help="marker device: live plot of commanded input and tracking error")
    # the names of mjteleop.sim.compose.ROBOTS (not imported here: MuJoCo loads after the GL choice)
    p.add_argument("--robot", default=None, choices=("panda", "menagerie-panda"),
                   help="panda (bundled, default) or menagerie-panda (MuJoCo Menagerie's, through robot_descriptions)")
    p.add_argument("--robot-xml", default=None, metavar="PATH", help="any MJCF arm, put in place of the Panda (with --ee-site)")
    p.add_argument("--ee-site", default=None, metavar="NAME", help="the end-effector site of the --robot-xml arm")
    p.add_argument("--out", default=None, metavar="FILE.hdf5", help="record demonstrations (robosuite/robomimic HDF5); appends to an existing file")
    p.add_argument("--keep-failed", action="store_true", help="also keep episodes that did not succeed")
    p.add_argument("--overwrite", action="store_true", help="replace --out instead of appending to it")
    p.add_argument("--cameras", default=None, metavar="CAM,...", help="also record camera images, e.g. agentview,robot0_eye_in_hand")
    p.add_argument("--image-size", type=_positive_int, default=84, metavar="PX", help="camera image height and width (default 84)")
    p.add_argument("--image-convention", choices=IMAGE_CONVENTIONS, default=IMAGE_CONVENTIONS[0],
                   help="store images upright (default) or vertically flipped as robosuite's renderer does (opengl)")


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
    _add_data_parsers(commands)
    return parser


def _replay_command(args: argparse.Namespace) -> int:
    from mjteleop.display import prepare_gl

    mode = args.render or ("offscreen" if args.video else "native")
    prepare_gl("offscreen" if args.video else mode)  # before MuJoCo is imported
    from mjteleop.data.replay import Replayer

    replayer = Replayer(args.file, mode=args.mode, render=mode, video=args.video, camera=args.camera, assets=args.assets)
    try:
        results = replayer.run(args.demo)
    finally:
        replayer.close()
    print(f"max state divergence: {max(r.divergence for r in results):g}")
    return 0


def _info_command(args: argparse.Namespace) -> int:
    from mjteleop.data.info import info_table

    print(info_table(args.file))
    return 0


def _export_images_command(args: argparse.Namespace) -> int:
    from mjteleop.display import prepare_gl

    prepare_gl("offscreen")
    from mjteleop.data.export_images import export_images
    from mjteleop.data.images import parse_cameras

    done = export_images(args.file, parse_cameras(args.cameras), args.image_size, workers=args.workers,
                         convention=args.image_convention)
    print(f"added {args.cameras} images ({args.image_size} px) to {done} demos in {args.file}")
    return 0


def _add_data_parsers(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser("replay", help="replay recorded demonstrations from their states or actions")
    p.set_defaults(func=_replay_command)
    p.add_argument("file", metavar="FILE.hdf5")
    p.add_argument("--demo", default=None, metavar="demo_<k>", help="one demonstration (default: all, in order)")
    p.add_argument("--mode", default="actions", choices=("states", "actions"),
                   help="re-run the recorded actions (exact) or set the recorded states (default: actions)")
    p.add_argument("--render", default=None, choices=("native", "offscreen", "none"),
                   help="viewer window, offscreen renderer, or nothing (default: native; offscreen with --video)")
    p.add_argument("--video", default=None, metavar="OUT.mp4", help="write the replay to this video")
    p.add_argument("--camera", default=None, metavar="NAME", help="camera of the offscreen video (default: frontview)")
    p.add_argument("--assets", default=None, metavar="DIR",
                   help="where the meshes and textures of a file recorded elsewhere are, e.g. robosuite/models/assets "
                        "(default: an installed robosuite's)")
    p = commands.add_parser("info", help="table of the demonstrations in a file")
    p.set_defaults(func=_info_command)
    p.add_argument("file", metavar="FILE.hdf5")
    p = commands.add_parser("export-images", help="add camera observations to a recorded file by replaying it offscreen")
    p.set_defaults(func=_export_images_command)
    p.add_argument("file", metavar="FILE.hdf5")
    p.add_argument("--cameras", required=True, metavar="CAM,...", help="cameras to render, e.g. agentview,robot0_eye_in_hand")
    p.add_argument("--image-size", type=_positive_int, default=84, metavar="PX", help="image height and width (default 84)")
    p.add_argument("--image-convention", choices=IMAGE_CONVENTIONS, default=None,
                   help="upright or robosuite's flipped opengl (default: the file's own)")
    p.add_argument("--workers", type=_positive_int, default=1, metavar="N", help="worker processes (default 1)")


def _show_warning(message: Warning | str, category: type[Warning], *_: object) -> None:
    """Warnings as one line each, without the source line Python would add."""
    print(f"mjteleop: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    warnings.showwarning = _show_warning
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
