"""Command-line entry point: ``mjteleop lift|stack ...`` and the data and device commands.

Thin glue only: parse arguments, build the pieces from the package, run them, and turn every
:class:`~mjteleop.errors.MjteleopError` into one line on stderr with exit code 2.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from mjteleop.errors import MjteleopError

if TYPE_CHECKING:
    from mjteleop.devices.device import Device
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
  mjteleop lift --policy mymodule:act --device xbox     a policy drives, the pad takes over on any input
  mjteleop lift --policy robomimic:model.pth --device none --episodes 50
                                                        evaluate a robomimic checkpoint: success rate, mean length
in the viewer: F9 shows the device's controls; closing the window ends the session.
"""


EVALUATION_EPISODES = 10  # --device none --policy ... without --episodes


class UsageError(MjteleopError):
    """The command line itself is wrong."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and lets main() return 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{message} (see {self.prog} --help)")


def _render_mode(args: argparse.Namespace) -> str | None:
    """"native", "offscreen" or "none" for the commands that show the simulation; None for the others."""
    if not hasattr(args, "render"):
        return None
    evaluation = getattr(args, "device", None) == "none"  # a policy on its own needs no window
    return args.render or ("offscreen" if args.video else ("none" if evaluation else "native"))


def _task_command(args: argparse.Namespace) -> int:
    from mjteleop.display import open_display, prepare_gl, prepare_viewer

    if args.device == "none" and args.policy is None:
        raise UsageError("--device none runs a policy on its own: add --policy MODULE:CALLABLE (or scripted, robomimic:PATH.pth)")
    if args.device in ("mouse", "scripted") and args.policy is not None:
        raise UsageError(f"--policy hands over to a person's device (xbox, gamepad, keyboard, spacemouse, marker), not {args.device}; "
                         "--device none runs the policy alone")
    if args.takeover_grace < 0:
        raise UsageError(f"--takeover-grace must be 0 or more steps, not {args.takeover_grace}")
    evaluation = args.device == "none"
    mode = _render_mode(args)
    viewer = prepare_viewer() if mode == "native" else None  # these two before MuJoCo is imported
    prepare_gl("offscreen" if args.cameras else mode)  # camera observations render offscreen
    from mjteleop.env import TeleopEnv
    from mjteleop.session import Session

    if args.mapping is not None and args.device not in MAPPED_DEVICES:
        raise UsageError(f"--mapping applies to --device {', '.join(MAPPED_DEVICES)}, not {args.device}")
    if args.review and mode != "native":
        raise UsageError("--review holds each finished episode in the viewer: use it with --render native")
    scene, robot, notes = _robot(args)
    if args.look != "builtin":
        scene = _look_scene(args, scene)
    for note in notes:
        print(f"mjteleop: {note}")
    if args.device == "mouse":
        from mjteleop.display.drag_target import drag_target_scene

        if scene is not None:
            raise UsageError("--device mouse drives the bundled panda only; drop --robot/--robot-xml")
        env = TeleopEnv(args.task, scene=drag_target_scene(args.task), controller=args.controller)
    else:
        env = TeleopEnv(args.task, robot=robot, scene=scene, controller=args.controller, gains=_appended_gains(args))
    if not env.controller.gripper_ids:
        if not args.allow_no_gripper:
            raise UsageError(
                f"no gripper found on {robot.name} ({env.task.__class__.__name__} needs one to grasp the cube); attach one "
                "with --gripper-xml PATH, or pass --allow-no-gripper to teleoperate the arm with grasping off"
            )
        warnings.warn(f"no gripper found on {robot.name}: grasping is off", stacklevel=1)
    policy = _policy(args) if args.policy is not None else None  # before the device: a bad --policy opens nothing
    device = policy if evaluation else _device(args, viewer)
    if policy is not None and not evaluation:
        from mjteleop.devices.takeover import Takeover

        device = Takeover(policy, device, grace_steps=args.takeover_grace, button=device.has_takeover_button)
    recorder = display = None
    try:
        recorder = _recorder(args, env, device)
        display = open_display(mode, env, device, camera=args.camera, video=args.video)
        for control, effect in device.bindings():
            print(f"  {control:<28} {effect}")
        max_fr = args.max_fr if args.max_fr is not None else (0.0 if evaluation and mode != "native" else 20.0)
        session = Session(env, device, max_fr=max_fr, recorder=recorder, display=display, review=args.review,
                          rumble=not args.no_rumble)
        episodes = args.episodes if args.episodes is not None or not evaluation else EVALUATION_EPISODES
        results = session.run(episodes, args.seed)
    finally:
        if display is not None:
            display.close()
        device.close()
        if recorder is not None:
            recorder.close()
            print(f"{recorder.kept} episodes written to {recorder.path}")
    if results:
        rate = sum(r.success for r in results) / len(results)
        length = sum(r.steps for r in results) / len(results)
        print(f"{len(results)} episodes, success rate {rate:.0%}, mean length {length:.1f} steps")
    return 0


def _device(args: argparse.Namespace, viewer: str | None) -> Device:
    """The human input device --device names."""
    from mjteleop.devices import make_device

    return make_device(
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
        viewer=viewer,
    )


def _policy(args: argparse.Namespace) -> Device:
    """The policy --policy names, as a device."""
    from mjteleop.devices.policy import make_policy

    return make_policy(args.policy, task=args.task, seed=args.seed)


def _appended_gains(args: argparse.Namespace):
    """The torque PD of the file --out appends to (files from before the native driver run the Python PD, and
    its episodes must replay with the file's settings); the default PD for a new file or one that cannot be read."""
    from mjteleop.sim.actuation import PDGains

    if args.out is None or args.overwrite or not Path(args.out).is_file():
        return PDGains()
    from mjteleop.data.layout import open_file, read_settings
    from mjteleop.data.replay import recorded_gains
    from mjteleop.errors import MjteleopError

    try:
        with open_file(args.out) as f:
            settings = read_settings(f) if "data" in f else None
        return recorded_gains(settings) if settings is not None and "gains" in settings else PDGains()
    except (MjteleopError, OSError, KeyError, TypeError, ValueError):
        return PDGains()  # the recorder says what is wrong with the file


def _recorder(args: argparse.Namespace, env: TeleopEnv, device: Device) -> HDF5Recorder | None:
    """The demonstration recorder the --out flags ask for."""
    if args.out is None:
        if args.cameras or args.keep_failed or args.overwrite:
            raise UsageError("--cameras, --keep-failed and --overwrite need --out FILE.hdf5")
        return None
    from mjteleop.data.images import parse_cameras
    from mjteleop.data.recorder import HDF5Recorder
    from mjteleop.devices.takeover import Takeover

    cameras = parse_cameras(args.cameras) if args.cameras else ()
    return HDF5Recorder(args.out, env, device=args.device, keep_failed=args.keep_failed, overwrite=args.overwrite,
                        cameras=cameras, image_size=args.image_size, image_convention=args.image_convention,
                        policy=args.policy, takeover=device if isinstance(device, Takeover) else None)


def _positive_int(text: str) -> int:
    """argparse type: an integer of at least 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, not {text!r}")
    return value


MAX_SEED = 2**32 - 1  # numpy seeds any size, but seed + episode is stored as an HDF5 integer


def _seed(text: str) -> int:
    """argparse type: a seed from 0 to MAX_SEED."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected an integer from 0 to {MAX_SEED}, not {text!r}")
    return value


def _sensitivity(text: str) -> float:
    """argparse type: a finite scale of at least 0 (NaN or inf would record NaN actions)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number of at least 0, not {text!r}")
    return value


MAPPED_DEVICES = ("xbox", "gamepad", "keyboard")


def _robot(args: argparse.Namespace) -> tuple[Scene | None, Robot, list[str]]:
    """The scene, robot and notes that the robot flags ask for (scene None: the bundled one)."""
    if args.robot is not None and args.robot_xml is not None:
        raise UsageError("give --robot or --robot-xml, not both")
    from mjteleop.sim.compose import RobotOptions, task_scene

    options = RobotOptions(
        robot=args.robot or "panda",
        robot_xml=args.robot_xml,
        ee_site=args.ee_site,
        ee_body=args.ee_body,
        ee_offset=args.ee_offset,
        gripper_xml=args.gripper_xml,
        gripper_open=args.gripper_open,
        robot_pos=args.robot_pos,
        robot_yaw=args.robot_yaw,
        home_qpos=args.home_qpos,
        flange=args.flange,
        gripper_actuator=args.gripper_actuator,
    )
    return task_scene(args.task, options)


def _look_scene(args: argparse.Namespace, scene: Scene | None) -> Scene | None:
    """The bundled scene in ``--look``; None (the builtin look) with one line when robosuite's assets are missing."""
    from mjteleop.sim.bundled import bundled_scene
    from mjteleop.sim.looks import LookError
    from mjteleop.tasks import TASKS

    if scene is not None or args.device == "mouse":
        raise UsageError(f"--look {args.look} dresses the bundled panda where robosuite has it; drop --robot, --robot-xml, "
                         "--robot-pos, --robot-yaw, --home-qpos and --device mouse")
    try:
        return bundled_scene(TASKS[args.task].scene, args.look, _assets(args))
    except LookError as exc:
        warnings.warn(f"{exc}: using the builtin look", stacklevel=1)
        return None


def _assets(args: argparse.Namespace) -> Path | None:
    return Path(args.assets) if args.assets is not None else None


def _floats(count: int | None = None):  # noqa: ANN202 - an argparse type
    """argparse type: comma-separated numbers (``count`` of them when given)."""

    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        if not values or (count is not None and len(values) != count):
            raise argparse.ArgumentTypeError(f"expected {count or 'some'} comma-separated numbers, not {text!r}")
        return values

    return parse


def _add_task_parser(commands: argparse._SubParsersAction, task: str) -> None:
    from mjteleop.devices import DEVICES

    p = commands.add_parser(task, help=f"teleoperate robosuite's {task.capitalize()} task", epilog=EXAMPLES,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=_task_command, task=task)
    p.add_argument("--device", default="keyboard", choices=(*DEVICES, "none"),
                   help="input device (default: keyboard); none: only the --policy drives (evaluation)")
    p.add_argument("--policy", default=None, metavar="MODULE:CALLABLE",
                   help="a policy drives (a callable from the observation dict to a 7-vector; scripted; or robomimic:PATH.pth) "
                        "and the device takes over on any input")
    p.add_argument("--takeover-grace", type=int, default=10, metavar="STEPS",
                   help="quiet steps after a takeover before the policy drives again (default 10 = 0.5 s)")
    p.add_argument("--render", default=None, choices=("native", "offscreen", "none"),
                   help="viewer window, offscreen video, or nothing (default: native; offscreen with --video)")
    p.add_argument("--camera", default=None, metavar="NAME",
                   help="camera to view from, e.g. agentview (default: free camera; offscreen: frontview)")
    p.add_argument("--video", default=None, metavar="OUT.mp4", help="write the offscreen rendering to this video")
    p.add_argument("--episodes", type=_positive_int, default=None,
                   help=f"episodes to run (default: until quit; {EVALUATION_EPISODES} with --device none)")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the first episode; episode k uses seed + k")
    p.add_argument("--max-fr", type=float, default=None,
                   help="control steps per second (default 20 = real time; 0 = as fast as possible, the default of --device none without a window)")
    p.add_argument("--pos-sensitivity", type=_sensitivity, default=1.0, help="scale of translation input")
    p.add_argument("--rot-sensitivity", type=_sensitivity, default=1.0, help="scale of rotation input")
    p.add_argument("--mapping", default=None, help="gamepad or keyboard mapping file (TOML or JSON)")
    p.add_argument("--camera-id", type=int, default=0, metavar="N", help="marker device: webcam index (default 0)")
    p.add_argument("--marker-video", default=None, metavar="FILE", help="marker device: read frames from a video file")
    p.add_argument("--marker-calibration", default=None, metavar="FILE.toml", help="marker device: camera intrinsics and marker layout")
    p.add_argument("--plot", action="store_true", help="marker device: live plot of commanded input and tracking error")
    # the names of mjteleop.sim.compose.ROBOTS (not imported here: MuJoCo loads after the GL choice)
    p.add_argument("--robot", default=None, choices=("panda", "menagerie-panda"),
                   help="panda (bundled, default) or menagerie-panda (MuJoCo Menagerie's, through robot_descriptions)")
    p.add_argument("--robot-xml", default=None, metavar="PATH", help="any MJCF arm, put in place of the Panda (with --ee-site or --ee-body)")
    p.add_argument("--ee-site", default=None, metavar="NAME",
                   help="the end-effector site of the --robot-xml arm (or of its --gripper-xml); its z axis approaches")
    p.add_argument("--ee-body", default=None, metavar="NAME", help="instead of --ee-site: a body's frame as the end effector")
    p.add_argument("--ee-offset", default=None, type=_floats(3), metavar="X,Y,Z", help="with --ee-body: m in the body's frame")
    p.add_argument("--gripper-xml", default=None, metavar="PATH",
                   help="attach this file's gripper at the robot's flange (a gripper file, or a robot file with a hand)")
    p.add_argument("--flange", default=None, metavar="BODY|SITE",
                   help="where --gripper-xml attaches (default: the site attachment_site, robosuite's right_hand body, "
                        "else the last link)")
    p.add_argument("--gripper-actuator", default=None, metavar="NAME",
                   help="the gripper's actuator, where several could be it (default: found from the model)")
    p.add_argument("--gripper-open", default=None, choices=("low", "high"),
                   help="which end of the gripper's ctrl range opens (default: found by moving the fingers)")
    p.add_argument("--allow-no-gripper", action="store_true", help="teleoperate an arm without a gripper (grasping off)")
    p.add_argument("--robot-pos", default=None, type=_floats(3), metavar="X,Y,Z",
                   help="where the robot's mount stands, world m (default -0.56,0,0.912, robosuite's)")
    p.add_argument("--robot-yaw", default=0.0, type=float, metavar="DEG", help="turn the robot about the vertical")
    p.add_argument("--home-qpos", default=None, type=_floats(), metavar="Q1,Q2,...",
                   help="the arm's home joints (default: the robot's home keyframe, else one found by IK)")
    p.add_argument("--controller", default="ik", choices=("ik", "osc"),
                   help="what turns actions into arm torques: ik (mink IK + joint PD, any arm; default) or osc "
                        "(robosuite's OSC_POSE: actions mean what they mean in robosuite)")
    p.add_argument("--out", default=None, metavar="FILE.hdf5", help="record demonstrations (robosuite/robomimic HDF5); appends to an existing file")
    p.add_argument("--keep-failed", action="store_true", help="also keep episodes that did not succeed")
    p.add_argument("--review", action="store_true",
                   help="hold each finished episode in the viewer: keep it (gripper button, Enter) or discard it (reset button, Backspace)")
    p.add_argument("--no-rumble", action="store_true", help="no haptic pulses on game controllers that have rumble")
    p.add_argument("--overwrite", action="store_true", help="replace --out instead of appending to it")
    p.add_argument("--cameras", default=None, metavar="CAM,...", help="also record camera images, e.g. agentview,robot0_eye_in_hand")
    p.add_argument("--image-size", type=_positive_int, default=84, metavar="PX", help="camera image height and width (default 84)")
    p.add_argument("--image-convention", choices=IMAGE_CONVENTIONS, default=IMAGE_CONVENTIONS[0],
                   help="store images upright (default) or vertically flipped as robosuite's renderer does (opengl)")
    _add_look_arguments(p, "builtin", "builtin (default): MuJoCo's own textures; robosuite: robosuite's meshes and textures")


def _add_look_arguments(p: argparse.ArgumentParser, default: str | None, what: str) -> None:
    # the names of mjteleop.sim.looks.LOOKS (not imported here: MuJoCo loads after the GL choice)
    p.add_argument("--look", default=default, choices=("builtin", "robosuite"), help=what)
    p.add_argument("--assets", default=None, metavar="DIR",
                   help="robosuite's models/assets folder, for --look robosuite (default: an installed robosuite's)")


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
    from mjteleop.display import prepare_gl, prepare_viewer

    mode = _render_mode(args)
    if mode == "native":
        prepare_viewer()  # before MuJoCo is imported, as is prepare_gl
    prepare_gl("offscreen" if args.video else mode)
    from mjteleop.data.check import check_file
    from mjteleop.data.replay import Replayer

    if args.overlay and args.video is None:
        raise UsageError("--overlay writes text into the --video frames: add --video OUT.mp4")
    if args.controller is not None and args.mode != "actions":
        raise UsageError("--controller picks what re-runs the actions: use it with --mode actions")
    if args.video is not None and mode == "native":
        raise UsageError("--video renders offscreen, the scrubbable viewer is --render native: choose one")
    problems = check_file(args.file, assets=args.assets)  # replay only what it can replay faithfully
    if problems:
        more = f" (and {len(problems) - 1} more: mjteleop info {args.file} --check)" if len(problems) > 1 else ""
        raise MjteleopError(problems[0] + more)
    replayer = Replayer(args.file, mode=args.mode, render=mode, video=args.video, camera=args.camera, overlay=args.overlay,
                        assets=args.assets, controller=args.controller)
    try:
        results = replayer.run(args.demo)
    finally:
        replayer.close()
    print(f"max state divergence: {max(r.divergence for r in results):g}")
    return 0


def _info_command(args: argparse.Namespace) -> int:
    from mjteleop.data.check import check_file, is_checked
    from mjteleop.data.info import info_table

    if args.check:
        problems = check_file(args.file)
        for line in problems:
            print(line, file=sys.stderr)
        if problems:
            return 2
        print(f"{args.file}: no problems found")
        return 0
    problems = [] if is_checked(args.file) else check_file(args.file)  # the table stays quick on a file mjteleop wrote
    try:
        print(info_table(args.file))
    except (OSError, RuntimeError, KeyError, ValueError, TypeError, UnicodeDecodeError) as exc:  # h5py on damage
        if not problems:
            raise
        raise MjteleopError(f"{problems[0]} (mjteleop info {args.file} --check lists every problem)") from exc
    if problems:
        print(f"mjteleop: warning: {len(problems)} problems (mjteleop info {args.file} --check lists them)", file=sys.stderr)
    return 0


def _merge_command(args: argparse.Namespace) -> int:
    from mjteleop.data.merge import merge

    demos = merge(args.files, args.out, allow_duplicates=args.allow_duplicates)
    print(f"merged {demos} demos from {len(args.files)} files into {args.out}")
    return 0


def _export_images_command(args: argparse.Namespace) -> int:
    from mjteleop.display import prepare_gl

    prepare_gl("offscreen")
    from mjteleop.data.export_images import export_images
    from mjteleop.data.images import parse_cameras

    done = export_images(args.file, parse_cameras(args.cameras), args.image_size, workers=args.workers,
                         convention=args.image_convention, look=args.look, assets=_assets(args))
    print(f"added {args.cameras} images ({args.image_size} px) to {done} demos in {args.file}")
    return 0


def _export_lerobot_command(args: argparse.Namespace) -> int:
    from mjteleop.display import prepare_gl

    prepare_gl("offscreen")
    from mjteleop.data.export_lerobot import export_lerobot
    from mjteleop.data.images import parse_cameras

    cameras = None if args.cameras is None else parse_cameras(args.cameras)
    episodes, frames = export_lerobot(args.file, args.out_dir, repo_id=args.repo_id, cameras=cameras, size=args.image_size,
                                      video=args.video, workers=args.workers, look=args.look, assets=_assets(args))
    print(f"wrote {episodes} episodes ({frames} frames) of {args.file} as a LeRobotDataset to {args.out_dir}")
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
    p.add_argument("--overlay", action="store_true", help="write task, demo, step and success into the --video frames")
    p.add_argument("--assets", default=None, metavar="DIR",
                   help="where the meshes and textures of a file recorded elsewhere are, e.g. robosuite/models/assets "
                        "(default: an installed robosuite's)")
    p.add_argument("--controller", default=None, choices=("ik", "osc"),
                   help="--mode actions: the controller to re-run the actions through (default: the one that recorded "
                        "the file; osc replays robosuite-recorded files' OSC_POSE actions)")
    p = commands.add_parser("info", help="table of the demonstrations in a file")
    p.set_defaults(func=_info_command)
    p.add_argument("file", metavar="FILE.hdf5")
    p.add_argument("--check", action="store_true",
                   help="validate everything replay and appending need; one line per problem, exit 2 if any")
    p = commands.add_parser("merge", help="combine demonstration files of one task and layout into a new file")
    p.set_defaults(func=_merge_command)
    p.add_argument("files", nargs="+", metavar="FILE.hdf5")
    p.add_argument("--out", required=True, metavar="OUT.hdf5", help="the merged file (must not exist yet)")
    p.add_argument("--allow-duplicates", action="store_true",
                   help="merge a demonstration that is given twice (one file twice, a link or copy of it) as two demos")
    p = commands.add_parser("export-images", help="add camera observations to a recorded file by replaying it offscreen")
    p.set_defaults(func=_export_images_command)
    p.add_argument("file", metavar="FILE.hdf5")
    p.add_argument("--cameras", required=True, metavar="CAM,...", help="cameras to render, e.g. agentview,robot0_eye_in_hand")
    p.add_argument("--image-size", type=_positive_int, default=84, metavar="PX", help="image height and width (default 84)")
    p.add_argument("--image-convention", choices=IMAGE_CONVENTIONS, default=None,
                   help="upright or robosuite's flipped opengl (default: the file's own)")
    p.add_argument("--workers", type=_positive_int, default=1, metavar="N", help="worker processes (default 1)")
    _add_look_arguments(p, None, "render in this look (default: the file's own)")
    p = commands.add_parser("export-lerobot", help="write a recorded file as a LeRobotDataset v3.0 (needs the lerobot extra)")
    p.set_defaults(func=_export_lerobot_command)
    p.add_argument("file", metavar="FILE.hdf5")
    p.add_argument("out_dir", metavar="OUT_DIR", help="a new folder for the dataset")
    p.add_argument("--repo-id", default=None, metavar="NAME", help="the dataset's repo_id (default: mjteleop/<file name>)")
    p.add_argument("--cameras", default=None, metavar="CAM,...",
                   help="camera streams, rendered from the states where the file has no images (default: the file's images)")
    p.add_argument("--image-size", type=_positive_int, default=None, metavar="PX",
                   help="image height and width (default: the file's images, else 84)")
    p.add_argument("--video", action=argparse.BooleanOptionalAction, default=True,
                   help="store camera streams as mp4 video (default) or as PNG images")
    p.add_argument("--workers", type=_positive_int, default=1, metavar="N", help="rendering worker processes (default 1)")
    _add_look_arguments(p, None, "render the camera streams in this look (default: the file's own)")


def _show_warning(message: Warning | str, category: type[Warning], *_: object) -> None:
    """Warnings as one line each, without the source line Python would add."""
    print(f"mjteleop: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    warnings.showwarning = _show_warning
    try:
        args = build_parser().parse_args(argv)
        if _render_mode(args) == "native":
            from mjteleop.display.mjpython import relaunch_under_mjpython

            relaunch_under_mjpython(sys.argv[1:] if argv is None else list(argv))  # macOS only
        return args.func(args)
    except MjteleopError as exc:
        print(f"mjteleop: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mjteleop: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `mjteleop info FILE | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit's flush
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
