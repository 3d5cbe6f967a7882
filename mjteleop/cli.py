"""Command-line entry point: ``mjteleop lift|stack ...`` and the data and device commands.

Thin glue only: parse arguments, build the pieces from the package, run them, and turn every
:class:`~mjteleop.errors.MjteleopError` into one line on stderr with exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from mjteleop.errors import MjteleopError

EXAMPLES = """examples:
  mjteleop lift --device xbox --out demos.hdf5          teleoperate Lift with an Xbox pad, record
  mjteleop stack --device keyboard                      Stack with the keyboard in the viewer
  mjteleop lift --device scripted --render none --episodes 10 --max-fr 0
                                                        10 headless expert episodes, fast
"""


class UsageError(MjteleopError):
    """The command line itself is wrong."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and lets main() return 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{message} (see {self.prog} --help)")


def _task_command(args: argparse.Namespace) -> int:
    from mjteleop.devices import make_device
    from mjteleop.env import TeleopEnv
    from mjteleop.session import Session

    env = TeleopEnv(args.task)
    device = make_device(
        args.device,
        task=args.task,
        seed=args.seed,
        pos_sensitivity=args.pos_sensitivity,
        rot_sensitivity=args.rot_sensitivity,
        mapping=args.mapping,
    )
    try:
        for control, effect in device.bindings():
            print(f"  {control:<28} {effect}")
        session = Session(env, device, max_fr=args.max_fr)
        results = session.run(args.episodes, args.seed)
    finally:
        device.close()
    if results:
        rate = sum(r.success for r in results) / len(results)
        print(f"{len(results)} episodes, success rate {rate:.0%}")
    return 0


def _add_task_parser(commands: argparse._SubParsersAction, task: str) -> None:
    from mjteleop.devices import DEVICES

    p = commands.add_parser(task, help=f"teleoperate robosuite's {task.capitalize()} task", epilog=EXAMPLES,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=_task_command, task=task)
    p.add_argument("--device", default="keyboard", choices=DEVICES, help="input device (default: keyboard)")
    p.add_argument("--render", default="native", choices=("native", "offscreen", "none"),
                   help="native viewer window, offscreen renderer, or nothing (default: native)")
    p.add_argument("--episodes", type=int, default=None, help="episodes to run (default: until quit)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode; episode k uses seed + k")
    p.add_argument("--max-fr", type=float, default=20.0, help="control steps per second (default 20 = real time; 0 = as fast as possible)")
    p.add_argument("--pos-sensitivity", type=float, default=1.0, help="scale of translation input")
    p.add_argument("--rot-sensitivity", type=float, default=1.0, help="scale of rotation input")
    p.add_argument("--mapping", default=None, help="gamepad or keyboard mapping file (TOML or JSON)")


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
