"""Typed requests of the Khepera II serial protocol (basic commands and gripper turret id 1).

Each command is one class, declared by its wire facts alone; the base classes derive the rest:

  class SetLed(Request, letter="L", reply=r.LedAck):   ``L,led,action`` -> ``l``
      led: Annotated[int, Span(0, 1)]                  the arguments, in wire order, with the
      action: Annotated[int, Span(0, 2)]               range the request checks when built

* ``letter`` (or ``sub`` for the gripper turret, sent as ``T,1,<sub>``) and ``args`` (fixed
  arguments sent before the fields) make ``encode()``;
* ``reply`` is the reply type; the reply's prefix is the lower-case letter (``t,1,<sub>``);
* ``values`` is how many values follow that prefix (default: one per field of the reply type),
  ``value_range`` the range each must lie in; the values become the reply type's fields.
"""

from __future__ import annotations

import dataclasses
import re
import typing
from dataclasses import dataclass
from typing import Annotated, Any, ClassVar, NamedTuple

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


class Span(NamedTuple):
    """The closed range an int field of a request may take (``Annotated[int, Span(lo, hi)]``)."""

    low: int
    high: int


Gain = Annotated[int, Span(0, 2**16 - 1)]
WheelSpeed = Annotated[int, Span(0, units.MAX_SPEED_UNITS)]
Acceleration = Annotated[int, Span(0, 255)]
TurretByte = Annotated[int, Span(0, units.TURRET_MAX)]


def _check_int(name: str, value: object, span: Span) -> None:
    if not isinstance(value, int) or isinstance(value, bool):
        raise InvalidArgument(f"{name} must be an int, got {value!r}")
    if not span.low <= value <= span.high:
        raise InvalidArgument(f"{name}={value} outside [{span.low}, {span.high}]")


def parse_int(text: str, line: str, request: Request | None = None) -> int:
    """Strict decimal integer (Python's int() would also take '+1', ' 1', '1_0')."""
    if not _DECIMAL.fullmatch(text):
        raise NonNumericValue(line, text, request)
    return int(text)


def _declare(cls: type, **given: object) -> None:
    """Set the class variables a subclass's class keywords gave; one left out keeps the base's."""
    for name, value in given.items():
        if value is not None:
            setattr(cls, name, value)


_SPANS: dict[type, dict[str, Span]] = {}  # request class -> its fields' spans, read once


def _spans(cls: type[Request]) -> dict[str, Span]:
    """Each field of a request class whose annotation carries a Span -> that Span."""
    if cls not in _SPANS:
        hints = typing.get_type_hints(cls, include_extras=True)
        _SPANS[cls] = {
            f.name: m
            for f in dataclasses.fields(cls)
            for m in getattr(hints[f.name], "__metadata__", ())
            if isinstance(m, Span)
        }
    return _SPANS[cls]


@dataclass(frozen=True)
class Request:
    """Base of every command: the class keywords of a subclass set the ClassVars below."""

    LETTER: ClassVar[str]
    REPLY: ClassVar[type[r.Reply]]
    VALUE_COUNT: ClassVar[int | None] = None  # None: one per field of REPLY
    VALUE_RANGE: ClassVar[tuple[int, int] | None] = None
    FIXED_ARGS: ClassVar[tuple[int, ...]] = ()

    def __init_subclass__(
        cls,
        *,
        letter: str | None = None,
        reply: type[r.Reply] | None = None,
        values: int | None = None,
        value_range: tuple[int, int] | None = None,
        args: tuple[int, ...] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init_subclass__(**kwargs)
        _declare(
            cls,
            LETTER=letter,
            REPLY=reply,
            VALUE_COUNT=values,
            VALUE_RANGE=value_range,
            FIXED_ARGS=args,
        )

    def __post_init__(self) -> None:
        for name, span in _spans(type(self)).items():
            _check_int(name, getattr(self, name), span)

    def args(self) -> tuple[int | str, ...]:
        fields = (getattr(self, f.name) for f in dataclasses.fields(self))
        return (*self.FIXED_ARGS, *(int(v) for v in fields))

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
        count = self.value_count()
        if len(values) != count:
            return WrongFieldCount(line, str(count), len(values), self)
        try:
            return self._build(values, line)
        except MalformedReply as error:
            return error

    def value_count(self) -> int:
        """How many values follow the reply's prefix."""
        if self.VALUE_COUNT is not None:
            return self.VALUE_COUNT
        return len(dataclasses.fields(self.REPLY))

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


@dataclass(frozen=True)
class _WheelPair(Request):
    """``<letter>,l,r``: one value per wheel, each within +-LIMIT (class keyword ``limit``)."""

    left: int
    right: int
    LIMIT: ClassVar[int] = units.MAX_SPEED_UNITS

    def __init_subclass__(cls, *, limit: int | None = None, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _declare(cls, LIMIT=limit)

    def __post_init__(self) -> None:
        for name in ("left", "right"):
            _check_int(name, getattr(self, name), Span(-self.LIMIT, self.LIMIT))


@dataclass(frozen=True)
class _PIDGains(Request):
    kp: Gain
    ki: Gain
    kd: Gain


@dataclass(frozen=True)
class _SensorArrayRead(Request, values=units.IR_COUNT, value_range=(0, units.IR_MAX)):
    """A read answered with one value per IR sensor."""

    REPLY: ClassVar[type[r.SensorReading]]

    def _make(self, numbers: list[int]) -> r.Reply:
        return self.REPLY(tuple(numbers))


class SetSpeedPID(_PIDGains, letter="A", reply=r.SpeedPIDAck):
    """``A,Kp,Ki,Kd`` speed controller gains (firmware defaults 3800, 800, 100)."""


@dataclass(frozen=True)
class ReadVersion(Request, letter="B", reply=r.VersionReply):
    """``B`` -> ``b,<bios>,<protocol>`` (kept as text)."""

    def _build(self, values: list[str], line: str) -> r.Reply:
        return r.VersionReply(values[0], values[1])


class SetPosition(_WheelPair, letter="C", reply=r.PositionAck, limit=units.POSITION_TARGET_LIMIT):
    """``C,l,r``: drive each wheel to an absolute counter value (pulses), J profile."""


class SetSpeed(_WheelPair, letter="D", reply=r.SpeedAck):
    """``D,l,r``: wheel speeds in pulses/10 ms (8 mm/s each), -127..127."""


class ReadSpeed(Request, letter="E", reply=r.SpeedReading):
    """``E`` -> ``e,l,r`` pulses/10 ms."""


class SetPositionPID(_PIDGains, letter="F", reply=r.PositionPIDAck):
    """``F,Kp,Ki,Kd`` position controller gains (firmware defaults 3000, 20, 4000)."""


class SetCounters(_WheelPair, letter="G", reply=r.CountersSetAck, limit=units.COUNTER_MAX):
    """``G,l,r``: set the position counters."""


class ResetEncoders(Request, letter="G", reply=r.CountersSetAck, args=(0, 0)):
    """``G,0,0``."""


class ReadEncoders(
    Request,
    letter="H",
    reply=r.EncoderReading,
    value_range=(units.COUNTER_MIN, units.COUNTER_MAX),
):
    """``H`` -> ``h,l,r`` pulses (0.08 mm each)."""


@dataclass(frozen=True)
class SetProfile(Request, letter="J", reply=r.ProfileAck):
    """``J,max_speed_l,acc_l,max_speed_r,acc_r`` for position control (defaults 20, 64)."""

    max_speed_left: WheelSpeed = 20
    acc_left: Acceleration = 64
    max_speed_right: WheelSpeed = 20
    acc_right: Acceleration = 64


class ReadMotionStatus(Request, letter="K", reply=r.MotionStatus):
    """``K`` -> ``k,status_l,mode_l,error_l,status_r,mode_r,error_r``."""


@dataclass(frozen=True)
class SetLed(Request, letter="L", reply=r.LedAck):
    """``L,led,action``: led 0/1, action 0 off, 1 on, 2 toggle."""

    led: Annotated[int, Span(0, 1)]
    action: Annotated[int, Span(0, 2)]


class ReadProximity(_SensorArrayRead, letter="N", reply=r.ProximityReading):
    """``N`` -> ``n,v0..v7``."""


class ReadAmbient(_SensorArrayRead, letter="O", reply=r.AmbientReading):
    """``O`` -> ``o,v0..v7``."""


class SetPwm(_WheelPair, letter="P", reply=r.PwmAck, limit=units.MAX_PWM):
    """``P,l,r``: raw motor PWM, -255..255."""


# --- gripper turret (T,1,...) ----------------------------------------------------------------


@dataclass(frozen=True)
class TurretRequest(Request, letter="T", value_range=(0, units.TURRET_MAX)):
    """``T,<id>,<SUB>[,args]`` -> ``t,<id>,<sub>[,values]`` (class keyword ``sub``)."""

    TURRET_ID: ClassVar[int] = 1
    SUB: ClassVar[str]

    def __init_subclass__(cls, *, sub: str | None = None, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _declare(cls, SUB=sub)

    def args(self) -> tuple[int | str, ...]:
        return (self.TURRET_ID, self.SUB, *Request.args(self))

    def reply_prefix(self) -> tuple[str, ...]:
        return ("t", str(self.TURRET_ID), self.SUB.lower())


class GripperVersion(TurretRequest, sub="B", reply=r.GripperVersionReply):
    """``T,1,B`` -> ``t,1,b,<version>,<revision>``."""


@dataclass(frozen=True)
class SetGripper(TurretRequest, sub="D", reply=r.GripperAck):
    """``T,1,D,1`` closes the fingers, ``T,1,D,0`` opens them."""

    close: bool

    def __post_init__(self) -> None:
        if not isinstance(self.close, bool):
            raise InvalidArgument(f"close must be a bool, got {self.close!r}")


@dataclass(frozen=True)
class SetArm(TurretRequest, sub="E", reply=r.ArmAck):
    """``T,1,E,pos``: arm position 0..255, larger = lower (units.arm_position_from_fraction)."""

    position: TurretByte


class ReadResistivity(TurretRequest, sub="F", reply=r.Resistivity):
    """``T,1,F`` -> ``t,1,f,v``."""


class ReadObjectSensor(TurretRequest, sub="G", reply=r.ObjectSensor):
    """``T,1,G`` -> ``t,1,g,v``."""


class ReadGripper(TurretRequest, sub="H", reply=r.GripperPosition, args=(0,)):
    """``T,1,H,0`` -> ``t,1,h,v`` finger position (the selector is not echoed)."""


class ReadArm(TurretRequest, sub="H", reply=r.ArmPosition, args=(1,)):
    """``T,1,H,1`` -> ``t,1,h,v`` arm position."""


class ReadGripperJumpers(TurretRequest, sub="J", reply=r.GripperJumpers):
    """``T,1,J`` -> ``t,1,j,v``."""
