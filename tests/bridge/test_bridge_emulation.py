"""The standalone emulator (`nad bridge emulate`): a robot behind a pty that moves in real time."""

from __future__ import annotations

import os
import select
import time

from nad.services.bridge.emulator.emulation import EmulatedKhepera
from tests.helpers.waits import poll_until


def _ask(fd: int, command: str, timeout: float = 2.0) -> str:
    os.write(fd, command.encode() + b"\n")
    out = bytearray()
    deadline = time.monotonic() + timeout
    while not out.endswith(b"\r\n") and time.monotonic() < deadline:
        if select.select([fd], [], [], 0.1)[0]:
            out += os.read(fd, 4096)
    return out.decode().strip()


def test_a_position_command_ends_with_the_wheels_stopped_at_the_target() -> None:
    with EmulatedKhepera() as emu:
        fd = os.open(emu.path, os.O_RDWR | os.O_NOCTTY)
        try:
            assert _ask(fd, "G,0,0") == "g"
            assert _ask(fd, "C,300,-200") == "c"
            # the controller settles in well under a second
            poll_until(lambda: emu.emulator.state.speed_units == (0, 0), 10.0, 0.05)
            assert emu.emulator.state.speed_units == (0, 0)
            assert (emu.robot.left_speed, emu.robot.right_speed) == (0.0, 0.0)
            left, right = (int(v) for v in _ask(fd, "H").split(",")[1:])
            assert abs(left - 300) <= 2 and abs(right + 200) <= 2
            assert _ask(fd, "K").startswith("k,1,1,")  # target reached
        finally:
            os.close(fd)
