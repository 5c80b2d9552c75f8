"""The simulated robot behind an emulated Khepera II serial line (``nad-sim --serial-pty``).

The firmware emulator answers on its own thread; the physics runs on the simulator's. So the
emulator never touches the World: it reads a snapshot the simulator refreshes after every step
and leaves its commands in a slot the simulator applies before the next one, both under the
emulator's lock (the one every call of the emulator into its robot holds).
"""

from __future__ import annotations

from nad.services.bridge.emulator.firmware import FirmwareEmulator
from nad.services.bridge.emulator.pty_port import PtyPort
from nad.sim.world import Commands, World


class SerialRobot:
    """The EmulatedRobot interface of the firmware emulator, over a World. Not locked itself:
    the emulator calls it under its own lock, and :class:`SerialLine` takes that lock for the
    simulator's side (``refresh``, ``commands``)."""

    def __init__(self, world: World):
        self._left = self._right = 0.0
        self._arm: float | None = None
        self._gripper: str | None = None
        self.refresh(world)

    # -- simulator side -----------------------------------------------------------------------
    def refresh(self, world: World) -> None:
        self._pulses = world.encoder_pulses()
        values, _ = world.proximity()
        self._proximity = list(values)
        self._arm_now, self._opening, self._present = world.gripper()

    def commands(self) -> Commands:
        return Commands(left=self._left, right=self._right, arm=self._arm, gripper=self._gripper)

    # -- emulator side (EmulatedRobot) --------------------------------------------------------
    def set_wheel_speeds(self, left_mps: float, right_mps: float) -> None:
        self._left, self._right = left_mps, right_mps

    def encoder_pulses(self) -> tuple[int, int]:
        return self._pulses

    def proximity(self) -> list[int]:
        return list(self._proximity)

    def set_arm(self, fraction: float) -> None:
        self._arm = fraction

    def arm(self) -> float:
        return self._arm_now

    def set_gripper(self, close: bool) -> None:
        self._gripper = "close" if close else "open"

    def opening(self) -> float:
        return self._opening

    def object_present(self) -> bool:
        return self._present


class SerialLine:
    """A pty answering the Khepera II protocol from the simulated robot."""

    def __init__(self, world: World, link_path: str | None = None):
        self.robot = SerialRobot(world)
        self.emulator = FirmwareEmulator(self.robot)
        self.port = PtyPort(self.emulator.receive, link_path=link_path)

    def open(self) -> str:
        path = self.port.open()
        self.port.start()
        return path

    def commands(self) -> Commands:
        """What the serial line last commanded (the simulator applies it before its next step)."""
        with self.emulator.lock:
            return self.robot.commands()

    def after_step(self, world: World) -> None:
        with self.emulator.lock:
            self.robot.refresh(world)
        self.emulator.tick()

    def close(self) -> None:
        self.port.stop()
        self.port.close()
