"""An emulated Khepera II behind a pty, with switches for the faults a real line has.

``EmulatedKhepera`` = KinematicRobot (moving in real time in a thread) + FirmwareEmulator +
PtyPort. Clients open :attr:`path`. For fault tests and demos:
  muted      the robot reads commands but never answers (and does not execute them)
  garbage    bytes sent once, before the next reply (noise on the line)
  unplug()   the device vanishes (the pty closes); plug() brings a new one under the same
             ``link_path``
Every command the robot body receives is logged with its monotonic time in :attr:`log`
(``("wheels", t, (left, right))``, ``("arm", t, fraction)``, ``("gripper", t, close)``).
"""

from __future__ import annotations

import threading
import time
from typing import Any

from nad.services.bridge.emulator.fake_robot import KinematicRobot
from nad.services.bridge.emulator.firmware import FirmwareEmulator
from nad.services.bridge.emulator.pty_port import PtyPort


class _LoggingBody:
    """Passes the emulator's calls to the robot, logging the commands with their time."""

    def __init__(self, robot: KinematicRobot, log: list[tuple[str, float, Any]]) -> None:
        self._robot = robot
        self._log = log

    def set_wheel_speeds(self, left_mps: float, right_mps: float) -> None:
        self._log.append(("wheels", time.monotonic(), (left_mps, right_mps)))
        self._robot.set_wheel_speeds(left_mps, right_mps)

    def set_arm(self, fraction: float) -> None:
        self._log.append(("arm", time.monotonic(), fraction))
        self._robot.set_arm(fraction)

    def set_gripper(self, close: bool) -> None:
        self._log.append(("gripper", time.monotonic(), close))
        self._robot.set_gripper(close)

    def __getattr__(self, name: str) -> Any:  # the readings
        return getattr(self._robot, name)


class EmulatedKhepera:
    """A Khepera II behind a pseudo-terminal: the firmware emulator answering on a pty, driving a
    kinematic body, with faults (mute, garbage) to inject."""

    def __init__(
        self,
        robot: KinematicRobot | None = None,
        *,
        link_path: str | None = None,
        body_step_s: float = 0.01,
    ) -> None:
        self.robot = robot or KinematicRobot()
        self.log: list[tuple[str, float, Any]] = []
        self.emulator = FirmwareEmulator(_LoggingBody(self.robot, self.log))
        self.port = PtyPort(self._answer, link_path=link_path)
        self.muted = False
        self.garbage = b""
        self.body_step_s = body_step_s
        self._stop = threading.Event()
        self._body: threading.Thread | None = None

    @property
    def path(self) -> str:
        """The device clients open: the stable ``link_path`` if given (valid while unplugged)."""
        return self.port.link_path or self.port.slave_path

    def _answer(self, data: bytes) -> bytes:
        if self.muted:
            return b""
        noise, self.garbage = self.garbage, b""
        return noise + self.emulator.receive(data)

    # --- lifecycle ------------------------------------------------------------------------------

    def start(self) -> EmulatedKhepera:
        self.port.start()
        if self._body is None:
            self._stop.clear()
            self._body = threading.Thread(target=self._move, name="khepera-body", daemon=True)
            self._body.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._body is not None:
            self._body.join(timeout=2.0)
            self._body = None
        self.port.close()

    def __enter__(self) -> EmulatedKhepera:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def unplug(self) -> None:
        """The device vanishes: the pty pair closes (and ``link_path`` disappears)."""
        self.port.close()

    def plug(self) -> None:
        """A new device appears (under the same ``link_path``)."""
        self.port.open()
        self.port.start()

    def _move(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(self.body_step_s):
            now = time.monotonic()
            self.robot.advance(now - last)
            last = now
            self.emulator.tick()  # position control (C): without it the wheels never stop

    # --- what the robot was told ------------------------------------------------------------------

    def commands(self, kind: str) -> list[tuple[float, Any]]:
        return [(t, value) for k, t, value in list(self.log) if k == kind]
