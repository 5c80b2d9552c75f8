"""What several bridge tests do to the emulated robot."""

from __future__ import annotations

from nad.services.bridge.emulator.emulation import EmulatedKhepera


def without_turret(emu: EmulatedKhepera) -> None:
    """Make the emulated robot answer every gripper turret request (``T,...``) with the
    firmware's protocol error, as a Khepera without the turret does; the base still answers."""
    plain = emu.emulator.receive

    def no_turret(data: bytes) -> bytes:
        lines = data.replace(b"\r", b"\n").split(b"\n")
        return b"".join(
            b"z,Protocol error\r\n" if line.startswith(b"T") else plain(line + b"\n")
            for line in lines
            if line
        )

    emu.port.handler = no_turret
