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


def frame_bytes(frame: np.ndarray) -> bytes | None:
    """The bytes object ``frame`` is a whole C-ordered view of, else None: such a frame no one
    can write to (numpy refuses to make it writeable), so its bytes go into a message as they
    are."""
    base = frame.base
    while isinstance(base, np.ndarray):
        base = base.base
    if isinstance(base, bytes) and len(base) == frame.nbytes and frame.flags.c_contiguous:
        return base
    return None


def frozen(frame: np.ndarray) -> np.ndarray:
    """``frame`` as a read-only view of an immutable bytes object (itself if it is one): an
    image to share with anyone and to publish without copying it again."""
    if frame_bytes(frame) is not None:
        return frame
    data = np.ascontiguousarray(frame).tobytes()
    return np.frombuffer(data, dtype=frame.dtype).reshape(frame.shape)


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
        data=memoryview(_bytes_of(frame)),
        camera=model,
    )


def _bytes_of(frame: np.ndarray) -> bytes:
    """The frame's pixels as bytes: a frozen frame's own (no copy), else a copy."""
    data = frame_bytes(frame)
    return np.ascontiguousarray(frame).tobytes() if data is None else data
