"""The eight reflected-IR proximity sensors.

Each sensor sits on the body's rim and casts a small cone of rays. A ray that hits something at
distance d (from the sensor) contributes curve(d) times a weight that falls off toward the cone's
edge; the reading is the largest contribution or the sensor's background, whichever is larger,
plus seeded noise, as an integer 0-1023. The curve is the documented white-paper calibration
(mm -> value), extended to zero by 180 mm where the background takes over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk

from nad.bus_schemas.robot import IR_ANGLES_DEG, IR_ANGLES_RAD, IR_CALIBRATION_MM
from nad.sim import layers
from nad.sim.realism.spec import IDEAL, N_SENSORS, IRRealism
from nad.sim.robot import BODY_RADIUS
from nad.sim.scenario import IRSpec

POINTING_DEG = IR_ANGLES_DEG
MOUNT_DEG = (68.0, 43.0, 13.0, -13.0, -43.0, -68.0, -158.0, 158.0)  # positions on the rim
ANGLES = IR_ANGLES_RAD

# The documented calibration, saturated below 8 mm and fading to zero by 180 mm beyond it.
_CURVE = ((0.0, 1023.0), *IR_CALIBRATION_MM, (120.0, 55.0), (150.0, 25.0), (180.0, 0.0))
CURVE_MM = np.array([mm for mm, _ in _CURVE], dtype=float)
CURVE_VALUE = np.array([value for _, value in _CURVE], dtype=float)
MAX_RANGE = CURVE_MM[-1] / 1000.0
EDGE_WEIGHT = 0.8  # response of the cone's outermost rays relative to the axis


def curve(distance_m: float) -> float:
    """Noise-free reading for a white surface facing the sensor at this distance."""
    return float(np.interp(distance_m * 1000.0, CURVE_MM, CURVE_VALUE))


def _per_sensor(value: float | tuple[float, ...]) -> tuple[float, ...]:
    return (
        tuple(float(v) for v in value) if isinstance(value, tuple) else (float(value),) * N_SENSORS
    )


@dataclass(frozen=True)
class Scan:
    """One IR reading: the 8 values (0-1023), the sensors' angles (rad, robot frame) and the
    cast ray segments (arena frame, for pictures)."""

    values: list[int]
    angles: list[float]
    rays: list[
        tuple[tuple[float, float], tuple[float, float]]
    ]  # arena-frame segments, for pictures


class IRArray:
    """The 8 proximity sensors: raycasts per sensor in a cone, turned into counts with the
    background, noise and (with realism) reflectances, ambient light, gain and offset."""

    def __init__(self, spec: IRSpec, rng: np.random.Generator, realism: IRRealism = IDEAL.ir):
        """``realism``: drawn reflectances, ambient light and per-sensor gain and offset
        (default: none); they draw nothing, so ``rng`` gives the same noise either way."""
        self.spec, self.rng = spec, rng
        self.real = realism
        self.realistic = realism != IRRealism()
        self.gain = _per_sensor(realism.sensor_gain)
        self.offset = _per_sensor(realism.sensor_offset)
        lo, hi = spec.background
        self.background = rng.uniform(lo, hi, size=8)  # each real sensor has its own baseline
        n = spec.rays
        offsets = [0.0] if n == 1 else list(np.linspace(-spec.cone / 2, spec.cone / 2, n))
        half = spec.cone / 2 or 1.0
        # (mount x, mount y, ray angle, weight) in the robot frame
        self.rays = [
            (
                BODY_RADIUS * math.cos(math.radians(m)),
                BODY_RADIUS * math.sin(math.radians(m)),
                math.radians(p) + off,
                1.0 - (1.0 - EDGE_WEIGHT) * (abs(off) / half) ** 2,
            )
            for m, p in zip(MOUNT_DEG, POINTING_DEG, strict=True)
            for off in offsets
        ]

    def scan(
        self,
        space: pymunk.Space,
        body: pymunk.Body,
        query: pymunk.ShapeFilter = layers.IR_QUERY,
        reflect: dict[pymunk.Shape, float] | None = None,
    ) -> Scan:
        """One scan; ``reflect`` gives a shape's reflectance (missing: 1, white paper)."""
        px, py = body.position
        c, s = math.cos(body.angle), math.sin(body.angle)
        signal = [0.0] * 8
        segments = []
        per = self.spec.rays
        for k, (mx, my, ang, weight) in enumerate(self.rays):
            sx, sy = px + c * mx - s * my, py + s * mx + c * my
            dx, dy = math.cos(ang + body.angle), math.sin(ang + body.angle)
            end = (sx + dx * MAX_RANGE, sy + dy * MAX_RANGE)
            hit = space.segment_query_first((sx, sy), end, 0.0, query)
            if hit is not None:
                d = hit.alpha * MAX_RANGE
                value = weight * curve(d)
                if reflect is not None:
                    value *= reflect.get(hit.shape, 1.0)
                signal[k // per] = max(signal[k // per], value)
                end = (sx + dx * d, sy + dy * d)
            segments.append(((sx, sy), end))
        values = []
        noise = self.spec.noise
        draws = self.rng.standard_normal(16)
        real = self.realistic
        for i in range(8):
            sig = signal[i] * (1.0 + noise * draws[i])
            bg = self.background[i] + self.spec.background_noise * draws[8 + i]
            reading = (
                max(sig * self.gain[i], bg) + self.real.ambient + self.offset[i]
                if real
                else max(sig, bg)
            )
            values.append(int(min(1023, max(0, round(reading)))))
        return Scan(values, list(ANGLES), segments)
