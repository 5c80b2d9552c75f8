"""What the robot (real or simulated) reports: proximity, odometry, gripper, camera, clock."""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import msgspec

from nad.bus_schemas.header import Message


class Proximity(Message, frozen=True, kw_only=True):
    """The eight reflected-IR proximity sensors.

    values: raw readings 0-1023, larger = nearer (unitless reflectance, as the sensor gives it).
    angles: direction each sensor looks, rad, counter-clockwise from the robot's heading.
    """

    SCHEMA: ClassVar[str] = "nad.Proximity"
    values: list[int]
    angles: list[float]


class Odometry(Message, frozen=True, kw_only=True):
    """Wheel encoders and the pose integrated from them.

    left, right: distance each wheel has travelled since start, m (signed).
    x, y, theta: integrated pose in the odometry frame, m and rad.
    v, omega:    current path velocity (m/s) and turning rate (rad/s).
    """

    SCHEMA: ClassVar[str] = "nad.Odometry"
    left: float
    right: float
    x: float
    y: float
    theta: float
    v: float = 0.0
    omega: float = 0.0


class GripperState(Message, frozen=True, kw_only=True):
    """The gripper turret.

    arm:            arm position, 0.0 = fully raised, 1.0 = fully lowered.
    opening:        finger opening, 0.0 = closed, 1.0 = fully open.
    object_present: the optical barrier between the fingers sees something.
    """

    SCHEMA: ClassVar[str] = "nad.GripperState"
    arm: float
    opening: float
    object_present: bool


class Time(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """foxglove ``time``.

    sec:  whole seconds.
    nsec: nanoseconds within the second, 0-999999999.
    """

    sec: int
    nsec: int

    @classmethod
    def from_ns(cls, ns: int) -> Time:
        return cls(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


class CameraModel(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Pinhole camera on the robot, enough to turn an image row into a floor distance.

    height:     optical centre above the floor, m.
    tilt:       downward pitch of the optical axis, rad.
    hfov, vfov: full horizontal / vertical field of view, rad.
    fx, fy:     focal lengths, px.
    cx, cy:     principal point (column, row), px; pixel centres are on integers.
    forward:    optical centre ahead of the robot's centre, m.
    """

    height: float
    tilt: float
    hfov: float
    vfov: float
    fx: float
    fy: float
    cx: float
    cy: float
    forward: float = 0.0

    @classmethod
    def from_fov(
        cls,
        width: int,
        height: int,
        *,
        hfov: float,
        vfov: float,
        cam_height: float,
        tilt: float,
        forward: float = 0.0,
    ) -> CameraModel:
        """The centred pinhole model of a ``width`` x ``height`` image; pixel centres on integers."""
        if width <= 0 or height <= 0:
            raise ValueError(f"image size must be positive, got {width}x{height}")
        return cls(
            height=cam_height,
            tilt=tilt,
            hfov=hfov,
            vfov=vfov,
            fx=(width / 2) / math.tan(hfov / 2),
            fy=(height / 2) / math.tan(vfov / 2),
            cx=(width - 1) / 2,
            cy=(height - 1) / 2,
            forward=forward,
        )


class CameraImage(Message, frozen=True, kw_only=True):
    """One camera frame; the fields after ``header`` follow foxglove.RawImage.

    timestamp: when the frame was taken (the same instant as ``header.stamp``).
    frame_id:  ``camera``.
    width, height: image size, px.
    encoding:  pixel layout: ``bgr8`` (what sim and camera send), ``rgb8`` or ``mono8``.
    step:      bytes per image row (width x bytes per pixel).
    data:      the pixels, row by row from the top (raw bytes in msgpack, base64 in JSON). Give
               bytes or any buffer; a decoded frame holds a read-only view into the received
               payload, so the pixels are not copied once more on the way in.
    camera:    the camera model the frame was taken with.

    On the bus as msgpack (the pixels raw, no base64); frames recorded as JSON still decode.
    """

    SCHEMA: ClassVar[str] = "nad.CameraImage"
    FOXGLOVE_SCHEMA: ClassVar[str] = "foxglove.RawImage"
    WIRE: ClassVar[str] = "msgpack"
    timestamp: Time
    frame_id: str
    width: int
    height: int
    encoding: Literal["bgr8", "rgb8", "mono8"]
    step: int
    data: memoryview
    camera: CameraModel


class Clock(Message, frozen=True, kw_only=True):
    """Simulation time, one message per control tick; ``header.stamp`` is the tick's time.

    tick: control tick number, from 0.
    dt:   tick length, s.
    """

    SCHEMA: ClassVar[str] = "nad.Clock"
    tick: int
    dt: float
