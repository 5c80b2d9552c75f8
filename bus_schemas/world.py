"""Ground truth from the simulator, and the robot bridge's health."""

from __future__ import annotations

from typing import ClassVar, Literal

import msgspec

from bus_schemas.header import Message


class Pose2D(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Position (m) and heading (rad) in the arena frame (origin at a corner, x right, y up)."""

    x: float
    y: float
    theta: float


# omit_defaults: an unset optional is left out, never sent as null (Foxglove schemas have no null)
class BrickTruth(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True,
                 omit_defaults=True):
    name: str
    color: str
    pose: Pose2D
    grasped: bool = False
    patch: str | None = None


# omit_defaults: an unset optional is left out, never sent as null (Foxglove schemas have no null)
class SimTruth(Message, frozen=True, kw_only=True, omit_defaults=True):
    """Where everything really is. ``patch``: the ground patch a brick's centre lies in."""

    SCHEMA: ClassVar[str] = "nad.SimTruth"
    tick: int
    robot: Pose2D
    bricks: list[BrickTruth]
    arm: float
    opening: float
    grasped: str | None = None
    contacts: int = 0


class BridgeStatus(Message, frozen=True, kw_only=True):
    """Health of the serial link to a real robot."""

    SCHEMA: ClassVar[str] = "nad.BridgeStatus"
    state: Literal["connecting", "ok", "degraded", "disconnected", "stopped"]
    port: str
    message: str = ""
    timeouts: int = 0
    errors: int = 0
    reconnects: int = 0
