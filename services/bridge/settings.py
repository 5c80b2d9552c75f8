"""The bridge's serial line as options: ``nad-bridge`` and ``nad bridge probe`` take the same
``--port`` and ``--baud``, declared here once (the poll, deadman and reconnect options are
loop.LoopSettings', in node.py)."""

from __future__ import annotations

from dataclasses import dataclass, field

from nad.services.bridge.transport import DEFAULT_BAUDRATE, SUPPORTED_BAUDRATES
from nad.services.runtime.option_fields import option


@dataclass(frozen=True)
class LinkSettings:
    """The serial line to the robot: its device and the baud rate the robot's jumpers set."""

    port: str = field(
        metadata=option(
            "serial device of the robot (/dev/ttyUSB0), or any pyserial URL",
            metavar="PORT",
            required=True,
        )
    )
    baud: int = field(
        default=DEFAULT_BAUDRATE,
        metadata=option(
            f"baud rate set by the robot's jumpers (default {DEFAULT_BAUDRATE}; "
            f"one of {', '.join(map(str, SUPPORTED_BAUDRATES))})",
            choices=SUPPORTED_BAUDRATES,
            metavar="N",
        ),
    )
