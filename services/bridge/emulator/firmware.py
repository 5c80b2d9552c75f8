"""Sans-IO emulation of the Khepera II firmware's serial protocol, driving a robot interface.

``FirmwareEmulator(robot).receive(data)`` returns the reply bytes for every complete command
line in ``data`` (partial lines are kept for the next call). Replies end with CR LF, set
commands answer with their bare lower-case letter, unknown letters with ``Command not found``
and bad arguments with ``z,Protocol error`` (as the Khepera II BIOS answers them).

Choices where the real firmware's behaviour is unknown (documented, not guessed silently):
  * speeds beyond +-127 (D) and PWM beyond +-255 (P) saturate instead of being rejected;
  * E reports the speed the controller commands (the robot interface has no speed sensor);
  * K reports status 1 = target reached, mode 0 = speed / 1 = position, error = target - actual;
  * commands are case-sensitive (upper-case letters only), as every known client sends them;
  * turrets other than id 1 answer ``z,Protocol error`` (a client probing for a camera sees none);
  * I (read an A/D input) takes channels 0-5 and answers what ``analog()`` gives (default 0: no
    sensor is wired to the free inputs), clamped to 10 bits;
  * R / W (read / write a byte of an extension-bus module, relative address 0-63, byte 0-255)
    act on a 64-byte memory that answers R with the last byte W wrote there (0 before): no module
    is behind it (the gripper turret is driven through T, which nad uses; nad sends no R or W).
Position control (C) runs in :meth:`FirmwareEmulator.tick`, which every binding calls each step
(the simulator's per physics step, the standalone emulator's per body step); ``receive`` also
ticks once after a C so the wheels start at once.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from nad.services.bridge.protocol import units
from nad.services.bridge.protocol.errors import InvalidArgument, LineTooLong
from nad.services.bridge.protocol.framing import LineDecoder

PROTOCOL_ERROR = b"z,Protocol error\r\n"
COMMAND_NOT_FOUND = b"Command not found\r\n"
_DECIMAL = re.compile(r"-?[0-9]+")
SPEED_MODE, POSITION_MODE = 0, 1
ANALOG_CHANNELS = 6
EXTENSION_BUS_BYTES = 64


class EmulatedRobot(Protocol):
    """What the emulator needs from a robot body (a simulator or a test double), in SI units."""

    def set_wheel_speeds(self, left_mps: float, right_mps: float) -> None: ...

    def encoder_pulses(self) -> tuple[int, int]: ...

    def proximity(self) -> list[int]: ...

    def set_arm(self, fraction: float) -> None: ...

    def arm(self) -> float: ...

    def set_gripper(self, close: bool) -> None: ...

    def opening(self) -> float: ...

    def object_present(self) -> bool: ...


class _Rejected(Exception):
    """Internal: the command's arguments are wrong -> z,Protocol error."""


def _ints(args: list[str], count: int) -> list[int]:
    if len(args) != count or not all(_DECIMAL.fullmatch(a) for a in args):
        raise _Rejected
    return [int(a) for a in args]


def _quarter(error: int) -> int:
    """A quarter of the error, rounded half away from zero, never 0 for |error| >= 2."""
    magnitude = max(1, (abs(error) + 2) // 4)
    return magnitude if error > 0 else -magnitude


def _clamp(value: int, limit: int) -> int:
    return max(-limit, min(limit, value))


@dataclass
class FirmwareState:
    """Everything the firmware remembers between commands (inspectable by tests and the node)."""

    mode: int = SPEED_MODE
    speed_units: tuple[int, int] = (0, 0)
    counter_offset: tuple[int, int] = (0, 0)
    position_target: tuple[int, int] = (0, 0)
    profile: tuple[int, int, int, int] = (20, 64, 20, 64)
    speed_pid: tuple[int, int, int] = (3800, 800, 100)
    position_pid: tuple[int, int, int] = (3000, 20, 4000)
    leds: list[bool] = field(default_factory=lambda: [False, False])
    extension_bus: bytearray = field(default_factory=lambda: bytearray(EXTENSION_BUS_BYTES))
    gripper_closed: bool = False
    commands: int = 0
    errors: int = 0


class FirmwareEmulator:
    """The Khepera II serial protocol as the robot's firmware answers it: parses command lines and
    replies from an emulated robot's state."""

    def __init__(
        self,
        robot: EmulatedRobot,
        *,
        bios_version: str = "5.02",
        protocol_version: str = "5.01",
        gripper_version: tuple[int, int] = (1, 0),
        ambient: Callable[[], list[int]] | None = None,
        analog: Callable[[], list[int]] | None = None,
        max_line: int = 128,
        position_tolerance: int = 2,
    ) -> None:
        self.robot = robot
        self.state = FirmwareState()
        self._version = f"{bios_version},{protocol_version}"
        self._gripper_version = gripper_version
        self._ambient = ambient or (lambda: [units.AMBIENT_DARK] * units.IR_COUNT)
        self._analog = analog or (lambda: [0] * ANALOG_CHANNELS)
        self._decoder = LineDecoder(max_line, max_buffer=max(4096, 2 * max_line))
        self._tolerance = position_tolerance
        # receive() runs in the pty pump thread, tick() in the simulation's: every call into the
        # robot holds it (a robot's other side may take it too: ``lock``)
        self.lock = threading.RLock()
        self._handlers: dict[str, Callable[[list[str]], str]] = {
            "A": self._set_speed_pid,
            "B": lambda args: self._no_args(args, f"b,{self._version}"),
            "C": self._set_position,
            "D": self._set_speed,
            "E": lambda args: self._no_args(args, "e,{},{}".format(*self.state.speed_units)),
            "F": self._set_position_pid,
            "G": self._set_counters,
            "H": lambda args: self._no_args(args, "h,{},{}".format(*self.counters())),
            "I": self._read_analog,
            "J": self._set_profile,
            "K": lambda args: self._no_args(args, self._motion_status()),
            "L": self._set_led,
            "N": lambda args: self._no_args(args, self._sensor_line("n", self.robot.proximity())),
            "O": lambda args: self._no_args(args, self._sensor_line("o", self._ambient())),
            "P": self._set_pwm,
            "R": self._read_bus,
            "T": self._turret,
            "W": self._write_bus,
        }

    # --- byte interface ----------------------------------------------------------------------

    def receive(self, data: bytes) -> bytes:
        """Bytes from the host -> reply bytes for every command line completed by them."""
        with self.lock:
            return self._receive(data)

    def _receive(self, data: bytes) -> bytes:
        out = bytearray()
        step = self._decoder.max_buffer // 2
        for start in range(0, len(data), step):
            self._decoder.feed(data[start : start + step])
            while (line := self._decoder.next_line()) is not None:
                if isinstance(line, LineTooLong):
                    self.state.errors += 1
                    out += PROTOCOL_ERROR
                else:
                    out += self.execute(line)
        return bytes(out)

    def execute(self, line: str) -> bytes:
        """One command line (without its end) -> its reply line (with CR LF)."""
        self.state.commands += 1
        handler = self._handlers.get(line[:1])
        if handler is None:
            self.state.errors += 1
            return COMMAND_NOT_FOUND
        rest = line[1:]
        if rest and not rest.startswith(","):
            self.state.errors += 1
            return PROTOCOL_ERROR
        try:
            reply = handler(rest[1:].split(",") if rest else [])
        except (_Rejected, InvalidArgument):  # InvalidArgument: the robot gave a NaN reading
            self.state.errors += 1
            return PROTOCOL_ERROR
        return reply.encode("ascii") + b"\r\n"

    # --- controller ----------------------------------------------------------------------------

    def counters(self) -> tuple[int, int]:
        """Position counters as the firmware reports them (after G), 32-bit wrapped."""
        raw = self.robot.encoder_pulses()
        off = self.state.counter_offset
        return (units.wrap_counter(raw[0] - off[0]), units.wrap_counter(raw[1] - off[1]))

    def tick(self) -> None:
        """One step of the position controller (only does something after a C command)."""
        with self.lock:
            self._tick()

    def _tick(self) -> None:
        if self.state.mode != POSITION_MODE:
            return
        max_left, _, max_right, _ = self.state.profile
        errors = self._position_errors()
        # proportional approach, saturated at the J profile speed; a quarter of the error per
        # 10 ms settles in a few periods without overshoot on an ideal robot
        commands = tuple(
            0 if abs(err) <= self._tolerance else _clamp(_quarter(err), limit)
            for err, limit in zip(errors, (max_left, max_right), strict=True)
        )
        self._drive(commands[0], commands[1])

    def _position_errors(self) -> tuple[int, int]:
        pos = self.counters()
        target = self.state.position_target
        return (target[0] - pos[0], target[1] - pos[1])

    def _drive(self, left: int, right: int) -> None:
        self.state.speed_units = (left, right)
        self.robot.set_wheel_speeds(
            units.mps_from_speed_units(left), units.mps_from_speed_units(right)
        )

    def _motion_status(self) -> str:
        if self.state.mode == POSITION_MODE:
            errors = self._position_errors()
            fields = [(int(abs(err) <= self._tolerance), POSITION_MODE, err) for err in errors]
        else:
            fields = [(1, SPEED_MODE, 0), (1, SPEED_MODE, 0)]
        return "k," + ",".join(str(v) for wheel in fields for v in wheel)

    # --- basic commands ------------------------------------------------------------------------

    @staticmethod
    def _no_args(args: list[str], reply: str) -> str:
        if args:
            raise _Rejected
        return reply

    @staticmethod
    def _sensor_line(letter: str, values: list[int]) -> str:
        readings = [units.clamp_ir(v) for v in values]
        if len(readings) != units.IR_COUNT:
            raise _Rejected
        return letter + "," + ",".join(map(str, readings))

    def _set_speed_pid(self, args: list[str]) -> str:
        kp, ki, kd = _ints(args, 3)
        self.state.speed_pid = (kp, ki, kd)
        return "a"

    def _set_position_pid(self, args: list[str]) -> str:
        kp, ki, kd = _ints(args, 3)
        self.state.position_pid = (kp, ki, kd)
        return "f"

    def _set_speed(self, args: list[str]) -> str:
        left, right = _ints(args, 2)
        self.state.mode = SPEED_MODE
        self._drive(_clamp(left, units.MAX_SPEED_UNITS), _clamp(right, units.MAX_SPEED_UNITS))
        return "d"

    def _set_position(self, args: list[str]) -> str:
        left, right = _ints(args, 2)
        limit = units.POSITION_TARGET_LIMIT
        if abs(left) > limit or abs(right) > limit:
            raise _Rejected
        self.state.position_target = (left, right)
        self.state.mode = POSITION_MODE
        self._tick()
        return "c"

    def _set_counters(self, args: list[str]) -> str:
        left, right = _ints(args, 2)
        raw = self.robot.encoder_pulses()
        self.state.counter_offset = (raw[0] - left, raw[1] - right)
        return "g"

    def _set_profile(self, args: list[str]) -> str:
        speed_l, acc_l, speed_r, acc_r = _ints(args, 4)
        if min(speed_l, acc_l, speed_r, acc_r) < 0:
            raise _Rejected
        cap = units.MAX_SPEED_UNITS
        self.state.profile = (min(speed_l, cap), acc_l, min(speed_r, cap), acc_r)
        return "j"

    def _set_led(self, args: list[str]) -> str:
        led, action = _ints(args, 2)
        if led not in (0, 1) or action not in (0, 1, 2):
            raise _Rejected
        leds = self.state.leds
        leds[led] = (not leds[led]) if action == 2 else bool(action)
        return "l"

    def _set_pwm(self, args: list[str]) -> str:
        left, right = _ints(args, 2)
        self.state.mode = SPEED_MODE
        self.state.speed_units = (
            units.speed_units_from_mps(units.mps_from_pwm(left)),
            units.speed_units_from_mps(units.mps_from_pwm(right)),
        )
        self.robot.set_wheel_speeds(units.mps_from_pwm(left), units.mps_from_pwm(right))
        return "p"

    def _read_analog(self, args: list[str]) -> str:
        (channel,) = _ints(args, 1)
        values = self._analog()
        if not 0 <= channel < ANALOG_CHANNELS or len(values) != ANALOG_CHANNELS:
            raise _Rejected
        return f"i,{units.clamp_ir(values[channel])}"  # the same 10-bit A/D as the IR sensors

    def _read_bus(self, args: list[str]) -> str:
        (address,) = _ints(args, 1)
        if not 0 <= address < EXTENSION_BUS_BYTES:
            raise _Rejected
        return f"r,{self.state.extension_bus[address]}"

    def _write_bus(self, args: list[str]) -> str:
        address, value = _ints(args, 2)
        if not 0 <= address < EXTENSION_BUS_BYTES or not 0 <= value <= 255:
            raise _Rejected
        self.state.extension_bus[address] = value
        return "w"

    # --- gripper turret ------------------------------------------------------------------------

    def _turret(self, args: list[str]) -> str:
        if len(args) < 2 or args[0] != "1":
            raise _Rejected
        sub, params = args[1], args[2:]
        if sub == "B":
            _ints(params, 0)
            return "t,1,b,{},{}".format(*self._gripper_version)
        if sub == "D":
            (close,) = _ints(params, 1)
            if close not in (0, 1):
                raise _Rejected
            self.state.gripper_closed = bool(close)
            self.robot.set_gripper(bool(close))
            return "t,1,d"
        if sub == "E":
            (position,) = _ints(params, 1)
            if not 0 <= position <= units.TURRET_MAX:
                raise _Rejected
            self.robot.set_arm(units.arm_fraction_from_position(position))
            return "t,1,e"
        if sub == "H":
            (selector,) = _ints(params, 1)
            if selector == 0:
                return f"t,1,h,{units.finger_reading_from_opening(self.robot.opening())}"
            if selector == 1:
                return f"t,1,h,{units.arm_position_from_fraction(self.robot.arm())}"
            raise _Rejected
        _ints(params, 0)
        if sub == "F":
            return f"t,1,f,{units.resistivity_reading(self._holding())}"
        if sub == "G":
            return f"t,1,g,{units.object_sensor_reading(self.robot.object_present())}"
        if sub == "J":
            return "t,1,j,0"
        raise _Rejected

    def _holding(self) -> bool:
        """Fingers closed on an object: they stopped between closed and open."""
        return (
            self.state.gripper_closed and self.robot.object_present() and self.robot.opening() > 0.1
        )
