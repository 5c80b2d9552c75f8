"""Typed requests of the Khepera II serial protocol (basic commands and gripper turret id 1).

Each request encodes itself (``encode()``) and knows the reply it expects: the reply's prefix
fields (``n`` or ``t,1,h``), how many values follow, their range and the reply type.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import ClassVar

from nad.services.bridge.protocol import replies as r
from nad.services.bridge.protocol import units
from nad.services.bridge.protocol.errors import (
    InvalidArgument,
    MalformedReply,
    NonNumericValue,
    ValueOutOfRange,
    WrongFieldCount,
)

TERMINATORS = (b"\n", b"\r", b"\r\n")
_DECIMAL = re.compile(r"-?[0-9]+")


def _check_int(name: str, value: object, low: int, high: int) -> None:
    if not isinstance(value, int) or isinstance(value, bool):
        raise InvalidArgument(f"{name} must be an int, got {value!r}")
    if not low <= value <= high:
        raise InvalidArgument(f"{name}={value} outside [{low}, {high}]")


def parse_int(text: str, line: str, request: Request | None = None) -> int:
    """Strict decimal integer (Python's int() would also take '+1', ' 1', '1_0')."""
    if not _DECIMAL.fullmatch(text):
        raise NonNumericValue(line, text, request)
    return int(text)


@dataclass(frozen=True, slots=True)
class Request:
    """Base of every command. Subclasses set LETTER and the reply description."""

    LETTER: ClassVar[str]
    REPLY: ClassVar[type[r.Reply]]
    VALUE_COUNT: ClassVar[int] = 0
    VALUE_RANGE: ClassVar[tuple[int, int] | None] = None

    def args(self) -> tuple[int | str, ...]:
        return ()

    def command_text(self) -> str:
        return ",".join([self.LETTER, *map(str, self.args())])

    def encode(self, terminator: bytes = b"\n") -> bytes:
        if terminator not in TERMINATORS:
            raise InvalidArgument(f"terminator must be one of {TERMINATORS}, got {terminator!r}")
        return self.command_text().encode("ascii") + terminator

    def reply_prefix(self) -> tuple[str, ...]:
        return (self.LETTER.lower(),)

    def matches(self, fields: list[str]) -> bool:
        prefix = self.reply_prefix()
        return tuple(fields[: len(prefix)]) == prefix

    def parse_reply(self, fields: list[str], line: str) -> r.Reply | MalformedReply:
        """Values after a matching prefix -> the typed reply, or the typed error (returned)."""
        values = fields[len(self.reply_prefix()) :]
        if len(values) != self.VALUE_COUNT:
            return WrongFieldCount(line, str(self.VALUE_COUNT), len(values), self)
        try:
            return self._build(values, line)
        except MalformedReply as error:
            return error

    def _build(self, values: list[str], line: str) -> r.Reply:
        numbers = [parse_int(v, line, self) for v in values]
        if self.VALUE_RANGE is not None:
            low, high = self.VALUE_RANGE
            for n in numbers:
                if not low <= n <= high:
                    raise ValueOutOfRange(line, n, low, high, self)
        return self._make(numbers)

    def _make(self, numbers: list[int]) -> r.Reply:
        return self.REPLY(*numbers)


@dataclass(frozen=True, slots=True)
class _WheelPairCommand(Request):
    left: int
    right: int
    LIMIT: ClassVar[int] = units.MAX_SPEED_UNITS
    REPLY = r.Ack

    def __post_init__(self) -> None:
        _check_int("left", self.left, -self.LIMIT, self.LIMIT)
        _check_int("right", self.right, -self.LIMIT, self.LIMIT)

    def args(self) -> tuple[int, ...]:
        return (self.left, self.right)


@dataclass(frozen=True, slots=True)
class _PIDCommand(Request):
    kp: int
    ki: int
    kd: int

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            _check_int(name, getattr(self, name), 0, 2**16 - 1)

    def args(self) -> tuple[int, ...]:
        return (self.kp, self.ki, self.kd)


class SetSpeedPID(_PIDCommand):
    """``A,Kp,Ki,Kd`` speed controller gains (firmware defaults 3800, 800, 100)."""

    LETTER = "A"
    REPLY = r.SpeedPIDAck


@dataclass(frozen=True, slots=True)
class ReadVersion(Request):
    """``B`` -> ``b,<bios>,<protocol>``."""

    LETTER = "B"
    REPLY = r.VersionReply
    VALUE_COUNT = 2

    def _build(self, values: list[str], line: str) -> r.Reply:
        return r.VersionReply(values[0], values[1])


class SetPosition(_WheelPairCommand):
    """``C,l,r``: drive each wheel to an absolute counter value (pulses), J profile."""

    LETTER = "C"
    REPLY = r.PositionAck
    LIMIT = units.POSITION_TARGET_LIMIT


class SetSpeed(_WheelPairCommand):
    """``D,l,r``: wheel speeds in pulses/10 ms (8 mm/s each), -127..127."""

    LETTER = "D"
    REPLY = r.SpeedAck


@dataclass(frozen=True, slots=True)
class ReadSpeed(Request):
    """``E`` -> ``e,l,r`` pulses/10 ms."""

    LETTER = "E"
    REPLY = r.SpeedReading
    VALUE_COUNT = 2


class SetPositionPID(_PIDCommand):
    """``F,Kp,Ki,Kd`` position controller gains (firmware defaults 3000, 20, 4000)."""

    LETTER = "F"
    REPLY = r.PositionPIDAck


class SetCounters(_WheelPairCommand):
    """``G,l,r``: set the position counters."""

    LETTER = "G"
    REPLY = r.CountersSetAck
    LIMIT = units.COUNTER_MAX


@dataclass(frozen=True, slots=True)
class ResetEncoders(Request):
    """``G,0,0``."""

    LETTER = "G"
    REPLY = r.CountersSetAck

    def args(self) -> tuple[int, ...]:
        return (0, 0)


@dataclass(frozen=True, slots=True)
class ReadEncoders(Request):
    """``H`` -> ``h,l,r`` pulses (0.08 mm each)."""

    LETTER = "H"
    REPLY = r.EncoderReading
    VALUE_COUNT = 2
    VALUE_RANGE = (units.COUNTER_MIN, units.COUNTER_MAX)


@dataclass(frozen=True, slots=True)
class SetProfile(Request):
    """``J,max_speed_l,acc_l,max_speed_r,acc_r`` for position control (defaults 20, 64)."""

    LETTER = "J"
    REPLY = r.ProfileAck
    max_speed_left: int = 20
    acc_left: int = 64
    max_speed_right: int = 20
    acc_right: int = 64

    def __post_init__(self) -> None:
        for name in ("max_speed_left", "max_speed_right"):
            _check_int(name, getattr(self, name), 0, units.MAX_SPEED_UNITS)
        for name in ("acc_left", "acc_right"):
            _check_int(name, getattr(self, name), 0, 255)

    def args(self) -> tuple[int, ...]:
        return (self.max_speed_left, self.acc_left, self.max_speed_right, self.acc_right)


@dataclass(frozen=True, slots=True)
class ReadMotionStatus(Request):
    """``K`` -> ``k,status_l,mode_l,error_l,status_r,mode_r,error_r``."""

    LETTER = "K"
    REPLY = r.MotionStatus
    VALUE_COUNT = 6


@dataclass(frozen=True, slots=True)
class SetLed(Request):
    """``L,led,action``: led 0/1, action 0 off, 1 on, 2 toggle."""

    LETTER = "L"
    REPLY = r.LedAck
    led: int
    action: int

    def __post_init__(self) -> None:
        _check_int("led", self.led, 0, 1)
        _check_int("action", self.action, 0, 2)

    def args(self) -> tuple[int, ...]:
        return (self.led, self.action)


@dataclass(frozen=True, slots=True)
class _SensorArrayRead(Request):
    REPLY: ClassVar[type[r.SensorReading]]
    VALUE_COUNT = units.IR_COUNT
    VALUE_RANGE = (0, units.IR_MAX)

    def _make(self, numbers: list[int]) -> r.Reply:
        return self.REPLY(tuple(numbers))


class ReadProximity(_SensorArrayRead):
    """``N`` -> ``n,v0..v7``."""

    LETTER = "N"
    REPLY = r.ProximityReading


class ReadAmbient(_SensorArrayRead):
    """``O`` -> ``o,v0..v7``."""

    LETTER = "O"
    REPLY = r.AmbientReading


class SetPwm(_WheelPairCommand):
    """``P,l,r``: raw motor PWM, -255..255."""

    LETTER = "P"
    REPLY = r.PwmAck
    LIMIT = units.MAX_PWM


# --- gripper turret (T,1,...) ----------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class TurretRequest(Request):
    """``T,<id>,<SUB>[,args]`` -> ``t,<id>,<sub>[,values]``."""

    LETTER = "T"
    TURRET_ID: ClassVar[int] = 1
    SUB: ClassVar[str]
    VALUE_RANGE = (0, units.TURRET_MAX)

    def turret_args(self) -> tuple[int, ...]:
        return ()

    def args(self) -> tuple[int | str, ...]:
        return (self.TURRET_ID, self.SUB, *self.turret_args())

    def reply_prefix(self) -> tuple[str, ...]:
        return ("t", str(self.TURRET_ID), self.SUB.lower())


class GripperVersion(TurretRequest):
    """``T,1,B`` -> ``t,1,b,<version>,<revision>``."""

    SUB = "B"
    REPLY = r.GripperVersionReply
    VALUE_COUNT = 2


@dataclass(frozen=True, slots=True)
class SetGripper(TurretRequest):
    """``T,1,D,1`` closes the fingers, ``T,1,D,0`` opens them."""

    SUB = "D"
    REPLY = r.GripperAck
    close: bool

    def __post_init__(self) -> None:
        if not isinstance(self.close, bool):
            raise InvalidArgument(f"close must be a bool, got {self.close!r}")

    def turret_args(self) -> tuple[int, ...]:
        return (1 if self.close else 0,)


@dataclass(frozen=True, slots=True)
class SetArm(TurretRequest):
    """``T,1,E,pos``: arm position 0..255, larger = lower (units.arm_position_from_fraction)."""

    SUB = "E"
    REPLY = r.ArmAck
    position: int

    def __post_init__(self) -> None:
        _check_int("position", self.position, 0, units.TURRET_MAX)

    def turret_args(self) -> tuple[int, ...]:
        return (self.position,)


class ReadResistivity(TurretRequest):
    """``T,1,F`` -> ``t,1,f,v``."""

    SUB = "F"
    REPLY = r.Resistivity
    VALUE_COUNT = 1


class ReadObjectSensor(TurretRequest):
    """``T,1,G`` -> ``t,1,g,v``."""

    SUB = "G"
    REPLY = r.ObjectSensor
    VALUE_COUNT = 1


class ReadGripper(TurretRequest):
    """``T,1,H,0`` -> ``t,1,h,v`` finger position (the selector is not echoed)."""

    SUB = "H"
    REPLY = r.GripperPosition
    VALUE_COUNT = 1

    def turret_args(self) -> tuple[int, ...]:
        return (0,)


class ReadArm(TurretRequest):
    """``T,1,H,1`` -> ``t,1,h,v`` arm position."""

    SUB = "H"
    REPLY = r.ArmPosition
    VALUE_COUNT = 1

    def turret_args(self) -> tuple[int, ...]:
        return (1,)


class ReadGripperJumpers(TurretRequest):
    """``T,1,J`` -> ``t,1,j,v``."""

    SUB = "J"
    REPLY = r.GripperJumpers
    VALUE_COUNT = 1
