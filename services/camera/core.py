"""Frames to CameraImage messages; the camera model from the mounting and the field of view."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from nad.bus_schemas import UNSTAMPED, CameraImage, CameraModel, Time
from nad.bus_schemas.robot import CAMERA_FORWARD, CAMERA_HEIGHT, CAMERA_HFOV, CAMERA_TILT


@dataclass(frozen=True)
class Mounting:
    """How the camera sits on the robot (defaults: the simulator's camera, bus_schemas.robot)."""

    height: float = CAMERA_HEIGHT  # m above the floor
    tilt: float = CAMERA_TILT  # rad, pitched down
    hfov: float = CAMERA_HFOV  # rad, full horizontal field of view
    forward: float = CAMERA_FORWARD  # m ahead of the robot's centre

    def model(self, width: int, height: int) -> CameraModel:
        """Pinhole model of a ``width`` x ``height`` image with square pixels."""
        fx = (max(width, 1) / 2) / math.tan(self.hfov / 2)
        vfov = 2 * math.atan((height / 2) / fx)  # square pixels
        return CameraModel.from_fov(
            width,
            height,
            hfov=self.hfov,
            vfov=vfov,
            cam_height=self.height,
            tilt=self.tilt,
            forward=self.forward,
        )


def camera_image(
    frame: np.ndarray,
    stamp_ns: int,
    model: CameraModel,
    frame_id: str = "camera",
    taken_ns: int | None = None,
) -> CameraImage:
    """The CameraImage (header unstamped) of a BGR or grey frame taken at ``stamp_ns`` (or,
    for a frame delivered late, at ``taken_ns``: its ``timestamp``)."""
    if frame.ndim == 2:
        frame = np.repeat(frame[:, :, None], 3, axis=2)
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(f"expected an HxWx3 uint8 frame, got shape {frame.shape} {frame.dtype}")
    h, w = frame.shape[:2]
    return CameraImage(
        header=UNSTAMPED,
        timestamp=Time.from_ns(stamp_ns if taken_ns is None else taken_ns),
        frame_id=frame_id,
        width=w,
        height=h,
        encoding="bgr8",
        step=w * 3,
        data=memoryview(np.ascontiguousarray(frame).tobytes()),
        camera=model,
    )
