"""Real bus messages and a fake clock for the recorder tests."""

from __future__ import annotations

import math

import numpy as np
from msgspec.structs import replace

import nad.bus_schemas as bus
from nad.services.camera.core import camera_image

ROBOT = "khepera"
PROXIMITY = "nad/khepera/sensors/proximity"
ODOMETRY = "nad/khepera/sensors/odometry"
GRIPPER = "nad/khepera/sensors/gripper"
CAMERA = "nad/khepera/camera/image"
CLOCK = "nad/clock"

_ANGLES = [math.radians(a) for a in (90, 45, 10, -10, -45, -90, -180, 180)]
_CAMERA_MODEL = bus.CameraModel(
    height=0.06,
    tilt=0.61,
    hfov=math.radians(60),
    vfov=math.radians(45),
    fx=138.6,
    fy=144.9,
    cx=80,
    cy=60,
    forward=0.02,
)


def header(seq: int, stamp_ns: int, source: str = "sim") -> bus.Header:
    return bus.Header(stamp=stamp_ns, seq=seq, source=source)


def proximity(seq: int, stamp_ns: int, source: str = "sim") -> bytes:
    values = [(seq * 7 + i * 131) % 1024 for i in range(8)]
    return bus.encode(
        bus.Proximity(header=header(seq, stamp_ns, source), values=values, angles=_ANGLES)
    )


def odometry(seq: int, stamp_ns: int, source: str = "sim") -> bytes:
    return bus.encode(
        bus.Odometry(
            header=header(seq, stamp_ns, source),
            left=seq * 1e-4,
            right=seq * 1.1e-4,
            x=0.5,
            y=0.5,
            theta=seq * 1e-3,
        )
    )


def gripper(seq: int, stamp_ns: int, source: str = "sim") -> bytes:
    return bus.encode(
        bus.GripperState(
            header=header(seq, stamp_ns, source), arm=0.0, opening=1.0, object_present=seq % 2 == 0
        )
    )


def clock(seq: int, stamp_ns: int, source: str = "sim") -> bytes:
    return bus.encode(bus.Clock(header=header(seq, stamp_ns, source), tick=seq, dt=0.01))


def camera(
    seq: int, stamp_ns: int, source: str = "camera", width: int = 8, height: int = 6
) -> bytes:
    pixels = np.arange(seq, seq + width * height * 3, dtype=np.int64) % 256
    frame = camera_image(pixels.astype(np.uint8).reshape(height, width, 3), stamp_ns, _CAMERA_MODEL)
    return bus.encode(replace(frame, header=header(seq, stamp_ns, source)))


MAKERS = {PROXIMITY: proximity, ODOMETRY: odometry, GRIPPER: gripper, CLOCK: clock, CAMERA: camera}
TYPES = {
    PROXIMITY: bus.Proximity,
    ODOMETRY: bus.Odometry,
    GRIPPER: bus.GripperState,
    CLOCK: bus.Clock,
    CAMERA: bus.CameraImage,
}


def traffic(
    n_ticks: int,
    keys: tuple[str, ...] = (PROXIMITY, ODOMETRY, CLOCK),
    dt_ns: int = 10_000_000,
    t0_ns: int = 0,
) -> list[tuple[str, bytes, int]]:
    """(key, payload, stamp) for n_ticks control ticks, every key once per tick, seq = tick."""
    out = []
    for tick in range(n_ticks):
        stamp = t0_ns + tick * dt_ns
        for key in keys:
            out.append((key, MAKERS[key](tick, stamp), stamp))
    return out


class FakeClock:
    """Monotonic seconds that only move when told to."""

    def __init__(self, start: float = 100.0):
        self.now = start

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds


def read_file(path):
    """(summary, messages, metadata) of one MCAP file, read as any MCAP reader would."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = list(reader.iter_messages(log_time_order=False))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, messages, metadata
