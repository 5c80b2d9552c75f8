"""One poll of the robot's sensors: the requests, and their replies -> bus messages (SI).

All scales come from protocol/units.py; this module only assembles the messages the simulator sends too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from nad.bus_schemas import UNSTAMPED, GripperState, Proximity
from nad.services.bridge.protocol import replies as r
from nad.services.bridge.protocol import units
from nad.services.bridge.protocol.errors import (
    ErrorReply,
    KheperaProtocolError,
    MalformedReply,
    MissingReply,
)
from nad.services.bridge.protocol.requests import (
    ReadArm,
    ReadEncoders,
    ReadGripper,
    ReadObjectSensor,
    ReadProximity,
    Request,
)

POLL_REQUESTS: tuple[Request, ...] = (
    ReadProximity(),
    ReadEncoders(),
    ReadArm(),
    ReadGripper(),
    ReadObjectSensor(),
)


@dataclass(frozen=True)
class PollReadings:
    """What one poll got; a field is None when its reply was refused."""

    proximity: r.ProximityReading | None = None
    encoders: r.EncoderReading | None = None
    arm: r.ArmPosition | None = None
    fingers: r.GripperPosition | None = None
    object_sensor: r.ObjectSensor | None = None

    def proximity_message(self) -> Proximity | None:
        if self.proximity is None:
            return None
        return Proximity(
            header=UNSTAMPED, values=list(self.proximity.values), angles=list(units.IR_ANGLES_RAD)
        )

    def gripper_message(self) -> GripperState | None:
        if self.arm is None or self.fingers is None or self.object_sensor is None:
            return None
        return GripperState(
            header=UNSTAMPED,
            arm=units.arm_fraction_from_position(self.arm.value),
            opening=units.opening_from_finger_reading(self.fingers.value),
            object_present=units.object_present_from_sensor(self.object_sensor.value),
        )


_FIELD_OF = {
    r.ProximityReading: "proximity",
    r.EncoderReading: "encoders",
    r.ArmPosition: "arm",
    r.GripperPosition: "fingers",
    r.ObjectSensor: "object_sensor",
}


def collect(results: Sequence[r.Reply | KheperaProtocolError]) -> PollReadings:
    """The poll replies among ``results`` (other replies, e.g. command acks, are skipped)."""
    found: dict[str, Any] = {}  # field name -> its reply, of the type _FIELD_OF pairs with it
    for result in results:
        name = _FIELD_OF.get(type(result))
        if name is not None:
            found[name] = result
    return PollReadings(**found)


def misaligned(results: Sequence[r.Reply | KheperaProtocolError]) -> bool:
    """A garbled value or a skipped reply: the replies of this exchange cannot be trusted to
    belong to their requests (the arm and the finger replies share the prefix ``t,1,h``)."""
    return any(isinstance(x, MalformedReply | MissingReply) for x in results)


def refusals(results: Sequence[r.Reply | KheperaProtocolError]) -> list[ErrorReply]:
    """Requests the robot answered with an error line (z,Protocol error / Command not found)."""
    return [x for x in results if isinstance(x, ErrorReply) and not isinstance(x, MissingReply)]
