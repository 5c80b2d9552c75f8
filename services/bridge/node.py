"""The bridge node: a real Khepera II on the bus, on the same keys and types as the simulator.

Subscribes cmd/wheels, cmd/arm, cmd/gripper; publishes sensors/proximity, sensors/odometry,
sensors/gripper and bridge/status. The serial I/O runs in the SerialLoop's own thread (see
services/bridge/loop.py); the node thread only hands commands over, so bus dispatch never waits
for the serial line.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from nad.bus_schemas import Message
from nad.services.bridge.loop import LoopSettings, SerialLoop, check_setting
from nad.services.bridge.transport import DEFAULT_BAUDRATE, SUPPORTED_BAUDRATES, KheperaLink
from nad.services.runtime import Node

PUBLISHED = ("sensors/proximity", "sensors/odometry", "sensors/gripper", "bridge/status")
# after noise the link reads until the line is quiet; bounded so that shutdown stays quick
MAX_RESYNC_S = 0.25


class BusSink:
    """SerialLoop output -> typed publishers."""

    def __init__(self, node: Node) -> None:
        self.publishers = {suffix: node.publisher(suffix) for suffix in PUBLISHED}

    def publish(self, suffix: str, stamp: int, msg: Message) -> None:
        self.publishers[suffix].publish(msg, stamp)


def settings_from_args(args: argparse.Namespace) -> LoopSettings:
    return LoopSettings(
        rate_hz=args.rate,
        deadman_s=args.deadman,
        timeout_s=args.timeout,
        max_failures=args.max_failures,
        backoff_max_s=args.backoff_max,
    )


def build(node: Node, args: argparse.Namespace) -> Callable[[], None]:
    settings = settings_from_args(args)
    link = KheperaLink(
        args.port, baudrate=args.baud, timeout=settings.timeout_s, max_resync=MAX_RESYNC_S
    )
    # Readings are stamped on the wall clock, or with nad/clock's time under --sim-time (an
    # emulated robot in a simulation), so a recording has one time base.
    loop = SerialLoop(link, BusSink(node), settings, wall_ns=node.now_ns)
    node.subscribe("cmd/wheels", lambda msg, _key: loop.on_wheels(msg.left, msg.right))
    node.subscribe("cmd/arm", lambda msg, _key: loop.on_arm(msg.position))
    node.subscribe("cmd/gripper", lambda msg, _key: loop.on_gripper(msg.action))
    loop.start()
    return loop.stop


def _setting(name: str) -> Callable[[str], float]:
    """An option's parser that holds it to the LoopSettings rule of ``name``, before the bus opens."""
    kind = int if name == "max_failures" else float

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not a {'whole number' if kind is int else 'number'}"
            ) from None
        try:
            check_setting(name, value)
        except ValueError as err:
            raise argparse.ArgumentTypeError(f"{text!r} {str(err).split(': ', 1)[1]}") from None
        return value

    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("robot")
    _add_link_arguments(g)
    _add_polling_arguments(g)


def _add_link_arguments(g: argparse._ArgumentGroup) -> None:
    """The serial line and how readings are stamped; --probe."""
    g.add_argument(
        "--port",
        required=True,
        metavar="PORT",
        help="serial device of the robot (/dev/ttyUSB0), or any pyserial URL",
    )
    g.add_argument(
        "--baud",
        type=int,
        default=DEFAULT_BAUDRATE,
        choices=SUPPORTED_BAUDRATES,
        metavar="N",
        help=f"baud rate set by the robot's jumpers (default {DEFAULT_BAUDRATE}; "
        f"one of {', '.join(map(str, SUPPORTED_BAUDRATES))})",
    )
    g.add_argument(
        "--probe",
        action="store_true",
        help="print the firmware versions and one reading of every sensor, then exit "
        "(no bus needed)",
    )
    g.add_argument(
        "--sim-time",
        action="store_true",
        help="stamp readings with nad/clock's time (an emulated robot inside a simulation)",
    )


def _add_polling_arguments(g: argparse._ArgumentGroup) -> None:
    """How often the robot is polled, and how the bridge reacts to silence and failures."""
    g.add_argument(
        "--rate",
        type=_setting("rate_hz"),
        default=20.0,
        metavar="HZ",
        help="sensor polls per second (default 20)",
    )
    g.add_argument(
        "--deadman",
        type=_setting("deadman_s"),
        default=0.2,
        metavar="S",
        help="stop the wheels when no wheel command came for S seconds (default 0.2)",
    )
    g.add_argument(
        "--timeout",
        type=_setting("timeout_s"),
        default=0.2,
        metavar="S",
        help="wait at most S seconds for the replies of one exchange (default 0.2)",
    )
    g.add_argument(
        "--max-failures",
        type=_setting("max_failures"),
        default=3,
        metavar="N",
        help="failed exchanges in a row before the port is closed and reopened (default 3)",
    )
    g.add_argument(
        "--backoff-max",
        type=_setting("backoff_max_s"),
        default=2.0,
        metavar="S",
        help="longest wait between reopen attempts; starts at 0.1 s, doubling (default 2)",
    )
