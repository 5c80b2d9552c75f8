"""``nad bridge ...``: check a robot's serial link, or serve an emulated robot on a pty."""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from nad.services.bridge.probe import probe
from nad.services.bridge.settings import LinkSettings
from nad.services.runtime.option_fields import add_field_options
from nad.services.runtime.subcommands import add_group


def register(subparsers: argparse._SubParsersAction) -> None:
    sub = add_group(
        subparsers,
        "bridge",
        help="the Khepera II serial link (probe a robot, emulate one)",
        description="Tools for the serial link to a real Khepera II. The bridge service itself "
        "is nad-bridge (python -m nad.services.bridge).",
    )

    p = sub.add_parser(
        "probe",
        help="print the firmware versions and one reading of every sensor",
        description="Open the port, print the firmware and gripper versions and one reading of "
        "every sensor in SI and raw units, and exit 0 (1 with the reason if the robot "
        "does not answer). Needs no bus.",
    )
    add_field_options(p, LinkSettings)
    p.add_argument(
        "--timeout",
        type=float,
        default=0.5,
        metavar="S",
        help="wait at most S seconds per reply (default 0.5)",
    )
    p.set_defaults(func=lambda args: probe(args.port, args.baud, args.timeout))

    e = sub.add_parser(
        "emulate",
        help="serve an emulated robot on a pseudo-terminal",
        description="Run the firmware emulator with an ideal kinematic robot behind a pty, so "
        "nad-bridge (or nad bridge probe) can be tried without hardware. Prints the "
        "device path; runs until Ctrl-C.",
    )
    e.add_argument(
        "--link",
        metavar="PATH",
        help="also make PATH a symlink to the pty (a stable name for --port)",
    )
    e.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S s")
    e.set_defaults(func=_emulate)


def _emulate(args: argparse.Namespace) -> int:
    # imported here: `nad --help` need not load the emulator
    from nad.services.bridge.emulator.emulation import EmulatedKhepera

    done = threading.Event()
    previous = {s: signal.signal(s, lambda *_: done.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with EmulatedKhepera(link_path=args.link) as robot:
            print(robot.path, flush=True)
            done.wait(args.duration)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    print("emulator stopped", file=sys.stderr)
    return 0
