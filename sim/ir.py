"""The eight reflected-IR proximity sensors.

Each sensor sits on the body's rim and casts a small cone of rays. A ray that hits something at
distance d (from the sensor) contributes curve(d) times a weight that falls off toward the cone's
edge; the reading is the largest contribution or the sensor's background, whichever is larger,
plus seeded noise, as an integer 0-1023. The curve is the documented white-paper calibration
(mm -> value), extended to zero by 180 mm where the background takes over.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pymunk
from pymunk._chipmunk import ffi, lib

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
MAX_RANGE = float(CURVE_MM[-1] / 1000.0)  # a float: numpy scalars cost in every ray
EDGE_WEIGHT = 0.8  # response of the cone's outermost rays relative to the axis
# scans whose noise one call of the generator draws: its call costs ~8k instructions; few, so
# that the draws' floats come from Python's free list of floats (a hundred)
SCANS_DRAWN = 4


_MM, _VALUE = CURVE_MM.tolist(), CURVE_VALUE.tolist()


def curve(distance_m: float) -> float:
    """Noise-free reading for a white surface facing the sensor at this distance: the curve
    interpolated as ``np.interp`` does it, the same arithmetic on plain floats (a numpy call
    per hit costs more than the scan's other work)."""
    mm = distance_m * 1000.0
    j = bisect.bisect_right(_MM, mm) - 1
    if j < 0:
        return _VALUE[0]
    if j >= len(_MM) - 1:
        return _VALUE[-1]
    if _MM[j] == mm:
        return _VALUE[j]
    slope = (_VALUE[j + 1] - _VALUE[j]) / (_MM[j + 1] - _MM[j])
    return slope * (mm - _MM[j]) + _VALUE[j]


def _per_sensor(value: float | tuple[float, ...]) -> tuple[float, ...]:
    return (
        tuple(float(v) for v in value) if isinstance(value, tuple) else (float(value),) * N_SENSORS
    )


Segment = tuple[tuple[float, float], tuple[float, float]]
# a sensor as the scan uses it: mount (x, y) and its rays' (angle, weight) in the robot frame,
# then the centre (x, y, robot frame) and radius of a disc holding all of its rays
Sensor = tuple[float, float, list[tuple[float, float]], float, float, float]


class Cast(NamedTuple):
    """Where a scan's rays went: the body's pose then and the distance (m) of each ray that hit
    something (by index); its segments are drawn from these only when asked for."""

    sensors: list[Sensor]
    x: float
    y: float
    angle: float
    hits: dict[int, float]

    def segments(self) -> list[Segment]:
        """Each ray from its sensor to its hit or its full range, arena frame (the scan's
        arithmetic: the same floats)."""
        angle, hits = self.angle, self.hits
        c, s = math.cos(angle), math.sin(angle)
        out: list[Segment] = []
        for mx, my, cone, *_ in self.sensors:
            sx, sy = self.x + c * mx - s * my, self.y + s * mx + c * my
            for ang, _ in cone:
                dx, dy = math.cos(ang + angle), math.sin(ang + angle)
                d = hits.get(len(out), MAX_RANGE)
                out.append(((sx, sy), (sx + dx * d, sy + dy * d)))
        return out


@dataclass(frozen=True)
class Scan:
    """One IR reading: the 8 values (0-1023), the sensors' angles (rad, robot frame) and where
    its rays went (``rays``: the cast segments, arena frame, for pictures)."""

    values: list[int]
    angles: list[float]
    cast: Cast = field(repr=False, compare=False)

    @property
    def rays(self) -> list[Segment]:
        return self.cast.segments()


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
        self._background = self.background.tolist()
        # the noise of the next scans, 16 draws a scan, in the generator's order: one call for
        # SCANS_DRAWN scans gives the same values as one call of 16 per scan
        self._draws: list[float] = []
        self._drawn = 0  # draws of ``_draws`` already used
        n = spec.rays
        offsets = [0.0] if n == 1 else list(np.linspace(-spec.cone / 2, spec.cone / 2, n))
        half = spec.cone / 2 or 1.0
        self._info = ffi.new("cpSegmentQueryInfo *")  # each ray's hit, written by Chipmunk
        self._filters: dict[pymunk.ShapeFilter, Any] = {}  # query filter -> its C struct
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
        # the same per sensor (``Sensor``), as plain floats (the cone's offsets are numpy's:
        # the same values, but numpy scalars' arithmetic costs in every ray of every scan)
        self._sensors = [
            _sensor(group) for group in (self.rays[k : k + n] for k in range(0, len(self.rays), n))
        ]
        self._near = ffi.new("cpPointQueryInfo *")

    def scan(
        self,
        space: pymunk.Space,
        body: pymunk.Body,
        query: pymunk.ShapeFilter = layers.IR_QUERY,
        reflect: dict[pymunk.Shape, float] | None = None,
    ) -> Scan:
        """One scan; ``reflect`` gives a shape's reflectance (missing: 1, white paper)."""
        pos = lib.cpBodyGetPosition(body._body)
        px, py = pos.x, pos.y
        angle = lib.cpBodyGetAngle(body._body)
        c, s = math.cos(angle), math.sin(angle)
        signal = [0.0] * 8
        hits: dict[int, float] = {}
        # Chipmunk's queries themselves, into one result struct each: what
        # space.segment_query_first calls, without the Python objects it builds for every ray
        cp_space, info, near = space._space, self._info, self._near
        cp_query = self._filters.get(query)
        if cp_query is None:  # the filter as Chipmunk's struct, made once (not once per ray)
            cp_query = self._filters[query] = ffi.new("cpShapeFilter *", tuple(query))[0]
        cos, sin, first_hit = math.cos, math.sin, lib.cpSpaceSegmentQueryFirst
        nearest = lib.cpSpacePointQueryNearest
        k = -1  # the ray's index
        for i, (mx, my, cone, fx, fy, fr) in enumerate(self._sensors):
            # nothing (that the rays may hit) in the disc around all of this sensor's rays:
            # none of them hits anything (Chipmunk's same shapes, filter and index)
            if not nearest(
                cp_space, (px + c * fx - s * fy, py + s * fx + c * fy), fr, cp_query, near
            ):
                k += len(cone)
                continue
            sx, sy = px + c * mx - s * my, py + s * mx + c * my  # the sensor's rays start here
            start = (sx, sy)
            for ang, weight in cone:
                k += 1
                end = (sx + cos(ang + angle) * MAX_RANGE, sy + sin(ang + angle) * MAX_RANGE)
                shape = first_hit(cp_space, start, end, 0.0, cp_query, info)
                if shape:
                    d = hits[k] = info.alpha * MAX_RANGE
                    value = weight * curve(d)
                    if reflect is not None:
                        hit = pymunk.Shape._from_cp_shape(shape)
                        if hit is not None:
                            value *= reflect.get(hit, 1.0)
                    if value > signal[i]:
                        signal[i] = value
        return Scan(self._values(signal), list(ANGLES), Cast(self._sensors, px, py, angle, hits))

    def _values(self, signal: list[float]) -> list[int]:
        """The 8 counts from the rays' strongest signals: noise, background (and realism)."""
        noise, background_noise = self.spec.noise, self.spec.background_noise
        draws, at = self._draws, self._drawn
        if at == len(draws):  # plain floats: the same values, faster
            draws = self._draws = self.rng.standard_normal(16 * SCANS_DRAWN).tolist()
            at = 0
        self._drawn = at + 16
        background = self._background
        if not self.realistic:
            # max(sig, bg), round, clamped to 0..1023, by comparisons (what max and min return:
            # the first of equals; the same ints), not five calls a sensor
            out = []
            for i in range(8):
                sig = signal[i] * (1.0 + noise * draws[at + i])
                bg = background[i] + background_noise * draws[at + 8 + i]
                reading = round(bg if bg > sig else sig)
                out.append(0 if reading < 0 else 1023 if reading > 1023 else reading)
            return out
        values = []
        for i in range(8):
            sig = signal[i] * (1.0 + noise * draws[at + i])
            bg = background[i] + background_noise * draws[at + 8 + i]
            reading = max(sig * self.gain[i], bg) + self.real.ambient + self.offset[i]
            values.append(int(min(1023, max(0, round(reading)))))
        return values


def _sensor(rays: list[tuple[Any, Any, Any, Any]]) -> Sensor:
    """One sensor's rays (mount x, mount y, angle, weight) as the scan takes them: plain
    floats, and a disc around all of them (centre halfway along the middle ray; radius to the
    farthest end, plus a millimetre that no rounding of the rays' arithmetic comes near)."""
    mx, my = float(rays[0][0]), float(rays[0][1])
    cone = [(float(ang), float(weight)) for _, _, ang, weight in rays]
    axis = cone[len(cone) // 2][0]
    fx, fy = mx + MAX_RANGE / 2 * math.cos(axis), my + MAX_RANGE / 2 * math.sin(axis)
    ends = [(mx, my)] + [
        (mx + MAX_RANGE * math.cos(a), my + MAX_RANGE * math.sin(a)) for a, _ in cone
    ]
    radius = max(math.hypot(x - fx, y - fy) for x, y in ends)
    return mx, my, cone, fx, fy, radius + 1e-3
