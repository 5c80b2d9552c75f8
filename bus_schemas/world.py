"""Ground truth from the simulator, and the robot bridge's health."""

from __future__ import annotations

from typing import ClassVar, Literal

import msgspec

from nad.bus_schemas.header import Message


class Pose2D(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A pose in the arena frame (origin at a corner, x right, y up).

    x, y:  position, m.
    theta: heading, rad, counter-clockwise from the x axis.
    """

    x: float
    y: float
    theta: float


# omit_defaults: an unset optional is left out, never sent as null (Foxglove schemas have no null)
class BrickTruth(
    msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True, omit_defaults=True
):
    """One brick as it really is.

    name, color: as in the scenario.
    pose:    its centre and orientation.
    grasped: held between the fingers.
    patch:   the ground patch its centre lies in (omitted when none).
    """

    name: str
    color: str
    pose: Pose2D
    grasped: bool = False
    patch: str | None = None


class MoverTruth(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A scripted body (a scenario's ``[[movers]]``) where it really is.

    name: as in the scenario.
    x, y: its centre, m (its shape and heading are the scenario's).
    """

    name: str
    x: float
    y: float


# omit_defaults: an unset optional is left out, never sent as null (Foxglove schemas have no null)
class SimTruth(Message, frozen=True, kw_only=True, omit_defaults=True):
    """Where everything really is (the simulator's ground truth).

    tick:     control tick.
    robot:    the robot's pose.
    bricks:   every brick.
    arm:      arm position, 0.0 = fully raised, 1.0 = fully lowered.
    opening:  finger opening, 0.0 = closed, 1.0 = fully open.
    grasped:  name of the brick in the gripper (omitted when none).
    contacts: number of shapes (walls, obstacles, bricks) the robot touches now.
    movers:   every scripted body (omitted when the scenario has none).
    """

    SCHEMA: ClassVar[str] = "nad.SimTruth"
    tick: int
    robot: Pose2D
    bricks: list[BrickTruth]
    arm: float
    opening: float
    grasped: str | None = None
    contacts: int = 0
    movers: list[MoverTruth] = []


class BridgeStatus(Message, frozen=True, kw_only=True):
    """Health of the serial link to a real robot.

    state:   ``connecting``, ``ok``, ``degraded`` (replies fail now and then), ``disconnected``
             (retrying with backoff) or ``stopped``.
    port:    the serial device.
    message: why the state is what it is (the last error).
    timeouts, errors, reconnects: counts since the bridge started.
    """

    SCHEMA: ClassVar[str] = "nad.BridgeStatus"
    state: Literal["connecting", "ok", "degraded", "disconnected", "stopped"]
    port: str
    message: str = ""
    timeouts: int = 0
    errors: int = 0
    reconnects: int = 0
