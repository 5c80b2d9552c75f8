"""IR proximity readings -> obstacle clearances -> heading repellers and a speed cap.

Each sensor reading is turned into a clearance (distance from the robot's body, m) with the
Khepera II's IR curve (white paper, manual); a sensor that reads background has no obstacle. Following Bicho & Schoner,
sensor i contributes a repeller at its direction psi_i,
    f_i(phi) = lambda_i * (phi - psi_i) * exp(-(phi - psi_i)^2 / (2 sigma_i^2)),
with lambda_i = strength * exp(-clearance_i / decay) and an angular range sigma_i that grows as the
obstacle comes closer: sigma_i = atan(tan(half_width) + R / (R + clearance_i)).
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

from nad.services.motion.config import MotionConfig

SEEN_SENSOR = -1  # Obstacle.sensor of an obstacle the camera saw (no IR sensor)


@dataclass(frozen=True)
class Obstacle:
    """An obstacle felt by an IR sensor (or seen): its direction and clearance from the body."""

    sensor: int  # IR sensor index, or SEEN_SENSOR
    direction: float  # rad, robot frame
    clearance: float  # m from the body
    reading: float = math.nan  # the IR reading it came from (NaN: seen by the camera)
    weight: float = 1.0  # share of its repeller and speed cap that acts (approach.py relaxes it)


def clearance_from_reading(reading: float, config: MotionConfig) -> float | None:
    """Distance (m) from the body that gives ``reading``, or None for background."""
    if not math.isfinite(reading) or reading <= config.ir_floor:
        return None
    values, mm = _reversed_curve(config.ir_curve)
    return _interpolated(reading, values, mm) / 1000.0


@functools.lru_cache(maxsize=16)  # per curve (a config's), not per reading: 8 readings a tick
def _reversed_curve(
    curve: tuple[tuple[float, float], ...],
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The curve's readings and millimetres as floats, nearest last: the interpolation needs
    increasing readings, and readings fall with distance."""
    return tuple(float(p[1]) for p in curve[::-1]), tuple(float(p[0]) for p in curve[::-1])


def _interpolated(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    """``np.interp(x, xs, ys)`` for a finite ``x`` and strictly increasing ``xs``, by its own
    steps on plain floats (ends held, a knot's own value, else the segment's slope times the
    offset plus its start), so the same bits; a numpy call per reading cost more than motion's
    other work on it."""
    if x >= xs[-1]:
        return ys[-1]
    if x < xs[0]:
        return ys[0]
    j = bisect.bisect_right(xs, x) - 1
    if xs[j] == x:
        return ys[j]
    slope = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j])
    return slope * (x - xs[j]) + ys[j]


def obstacles(
    values: Sequence[float], angles: Sequence[float], config: MotionConfig
) -> list[Obstacle]:
    out = []
    for i, (reading, direction) in enumerate(zip(values, angles, strict=False)):
        clearance = clearance_from_reading(float(reading), config)
        if clearance is not None and math.isfinite(direction):
            out.append(Obstacle(i, float(direction), clearance, float(reading)))
    return out


def hit_point(obstacle: Obstacle, config: MotionConfig) -> tuple[float, float]:
    """Robot-frame point the sensor sees."""
    r = config.robot_radius + obstacle.clearance
    return r * math.cos(obstacle.direction), r * math.sin(obstacle.direction)


def unmask(
    found: list[Obstacle], known: Sequence[tuple[float, float]], config: MotionConfig
) -> list[Obstacle]:
    """Drop IR hits that are a known object (the target being approached, the held brick), so
    approaching or carrying a brick does not push the robot away from it."""
    if not known:
        return found
    keep = []
    for ob in found:
        hx, hy = hit_point(ob, config)
        if all(
            math.hypot(hx - kx, hy - ky) > config.mask_radius and not _in_view(ob, kx, ky, config)
            for kx, ky in known
        ):
            keep.append(ob)
    return keep


def _in_view(ob: Obstacle, kx: float, ky: float, config: MotionConfig) -> bool:
    """Is the known brick at (kx, ky) what this sensor sees? Its cone is wide: a brick close by
    and off the sensor's axis reflects from a point far from the axis (a hit point on the axis
    can then lie more than ``mask_radius`` from the brick's centre). So: the brick lies inside
    the cone, and its near face is at the measured range."""
    d = math.hypot(kx, ky)
    half = config.object_half_depth * math.sqrt(2)  # centre to corner
    if d <= half:
        return True
    off_axis = abs(wrap(math.atan2(ky, kx) - ob.direction))
    seen_range = config.robot_radius + ob.clearance
    return (
        off_axis <= config.sensor_half_width + math.atan(half / d)
        and abs(d - half - seen_range) <= config.mask_radius / 2
    )


def wrap(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def repeller_rate(found: list[Obstacle], config: MotionConfig) -> float:
    """Sum of the repellers at the current heading (phi = 0), rad/s; plus a small leftward bias
    proportional to the repeller strength, so an obstacle dead ahead (whose symmetric repellers
    cancel) is still passed on one side instead of stalling in front of it."""
    rate, strength = 0.0, 0.0
    radius = config.robot_radius
    for ob in found:
        lam = config.repeller_strength * math.exp(-ob.clearance / config.repeller_decay) * ob.weight
        sigma = math.atan(math.tan(config.sensor_half_width) + radius / (radius + ob.clearance))
        # phi - psi at phi = 0; +-pi stay as given so the rear-left (+180 deg) and rear-right
        # (-180 deg) sensors push in opposite directions instead of wrapping onto one side.
        delta = -ob.direction if abs(ob.direction) <= math.pi else wrap(-ob.direction)
        rate += lam * delta * math.exp(-delta * delta / (2 * sigma * sigma))
        if abs(delta) < math.pi / 2:
            strength += lam * math.exp(-delta * delta / (2 * sigma * sigma))
    return rate + config.tie_break * strength


def speed_cap(found: list[Obstacle], config: MotionConfig) -> float:
    """Largest path velocity allowed by the nearest obstacle seen by a front sensor."""
    # An obstacle off to the side is less in the way: its clearance counts 1/cos^2 larger, so a
    # robot sliding along an obstacle seen at 45 deg keeps moving.
    # A relaxed obstacle (weight below 1) caps by that share only.
    top = config.max_speed
    span = config.slow_clearance - config.stop_clearance
    cap = top
    for ob in found:
        if ob.sensor in config.front_sensors or (
            ob.sensor == SEEN_SENSOR and abs(ob.direction) < math.pi / 2
        ):
            share = (
                ob.clearance / max(math.cos(ob.direction) ** 2, 1e-3) - config.stop_clearance
            ) / span
            own = top * min(1.0, max(0.0, share))
            cap = min(cap, own + (top - own) * (1.0 - ob.weight))
    return cap
