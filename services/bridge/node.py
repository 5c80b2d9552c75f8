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
from nad.services.bridge.settings import LinkSettings
from nad.services.bridge.transport import KheperaLink
from nad.services.runtime import Node
from nad.services.runtime.option_fields import add_field_options, settings_from_args

PUBLISHED = ("sensors/proximity", "sensors/odometry", "sensors/gripper", "bridge/status")
# after noise the link reads until the line is quiet; bounded so that shutdown stays quick
MAX_RESYNC_S = 0.25


class BusSink:
    """SerialLoop output -> typed publishers."""

    def __init__(self, node: Node) -> None:
        self.publishers = {suffix: node.publisher(suffix) for suffix in PUBLISHED}

    def publish(self, suffix: str, stamp: int, msg: Message) -> None:
        self.publishers[suffix].publish(msg, stamp)


def loop_settings(args: argparse.Namespace) -> LoopSettings:
    """The loop's settings from its options (POLLING_OPTIONS: flag -> field)."""
    return LoopSettings(
        **{
            field: getattr(args, flag[2:].replace("-", "_"))
            for flag, field, _, _ in POLLING_OPTIONS
        }
    )


def build(node: Node, args: argparse.Namespace) -> Callable[[], None]:
    settings, line = loop_settings(args), settings_from_args(LinkSettings, args)
    link = KheperaLink(
        line.port, baudrate=line.baud, timeout=settings.timeout_s, max_resync=MAX_RESYNC_S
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
    add_field_options(g, LinkSettings)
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


# (option, LoopSettings field, metavar, help; {default} is the field's default)
POLLING_OPTIONS = (
    ("--rate", "rate_hz", "HZ", "sensor polls per second (default {default})"),
    (
        "--deadman",
        "deadman_s",
        "S",
        "stop the wheels when no wheel command came for S seconds (default {default})",
    ),
    (
        "--timeout",
        "timeout_s",
        "S",
        "wait at most S seconds for the replies of one exchange (default {default})",
    ),
    (
        "--max-failures",
        "max_failures",
        "N",
        "failed exchanges in a row before the port is closed and reopened (default {default})",
    ),
    (
        "--backoff-max",
        "backoff_max_s",
        "S",
        "longest wait between reopen attempts; starts at {initial:g} s, doubling "
        "(default {default})",
    ),
)


def _add_polling_arguments(g: argparse._ArgumentGroup) -> None:
    """How often the robot is polled, and how the bridge reacts to silence and failures."""
    defaults = LoopSettings()
    for flag, field, metavar, text in POLLING_OPTIONS:
        default = getattr(defaults, field)
        g.add_argument(
            flag,
            type=_setting(field),
            default=default,
            metavar=metavar,
            help=text.format(default=f"{default:g}", initial=defaults.backoff_initial_s),
        )
