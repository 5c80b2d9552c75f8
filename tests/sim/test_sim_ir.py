"""IR proximity: the documented curve, background, direction selectivity, noise, sensor rate."""

from __future__ import annotations

import math

import pytest

from nad.sim.ir import MOUNT_DEG, POINTING_DEG, curve
from nad.sim.robot import BODY_RADIUS
from nad.sim.world import Commands
from tests.sim.sim_testkit import make_world

DOCUMENTED = {10: 1000, 20: 450, 40: 190, 100: 80}  # mm -> value, Khepera manual, white paper


def _sensor(i: int) -> tuple[float, float, float]:
    """Sensor i's position (robot at 0.5, 0.5 heading +x) and pointing angle."""
    m = math.radians(MOUNT_DEG[i])
    return (
        0.5 + BODY_RADIUS * math.cos(m),
        0.5 + BODY_RADIUS * math.sin(m),
        math.radians(POINTING_DEG[i]),
    )


def test_curve_interpolates_the_documented_points():
    for mm, value in DOCUMENTED.items():
        assert curve(mm / 1000) == pytest.approx(value)
    assert curve(0.015) == pytest.approx((1000 + 450) / 2)
    assert curve(0.005) == 1023
    assert curve(0.5) == 0.0


@pytest.mark.parametrize("sensor", [2, 3])
@pytest.mark.parametrize("mm", sorted(DOCUMENTED))
def test_a_sheet_facing_the_sensor_reads_the_curve(sensor, mm):
    sx, sy, a = _sensor(sensor)
    d, depth = mm / 1000, 0.02
    sheet = {
        "shape": "box",
        "x": sx + (d + depth / 2) * math.cos(a),
        "y": sy + (d + depth / 2) * math.sin(a),
        "length": depth,
        "width": 0.2,
        "theta": a,
    }
    values, _ = make_world(obstacles=[sheet]).proximity()
    assert values[sensor] == pytest.approx(DOCUMENTED[mm], rel=0.01, abs=1)


@pytest.mark.parametrize("mm", sorted(DOCUMENTED))
def test_a_wall_in_front_reads_the_curve_at_sensors_2_and_3(mm):
    sensor_x = _sensor(2)[0]
    wall = {
        "shape": "box",
        "x": sensor_x + mm / 1000 + 0.01,
        "y": 0.5,
        "length": 0.02,
        "width": 0.4,
    }
    values, angles = make_world(obstacles=[wall]).proximity()
    # the sensors look 10 degrees off the wall's normal, so they read a little lower
    assert values[2] == pytest.approx(DOCUMENTED[mm], rel=0.03)
    assert values[3] == pytest.approx(DOCUMENTED[mm], rel=0.03)
    assert values[2] == values[3]
    assert max(values[0], values[5], values[6], values[7]) == 30


def test_nothing_in_range_reads_the_background():
    values, angles = make_world().proximity()
    assert values == [30] * 8
    assert angles == pytest.approx([math.radians(a) for a in POINTING_DEG])
    noisy = make_world(ir={"noise": 0.02, "background_noise": 3.0, "background": [20, 50]})
    for _ in range(20):
        noisy.step(Commands(), 0.02)
        assert all(5 <= v <= 65 for v in noisy.proximity()[0])


@pytest.mark.parametrize("sensor", range(8))
def test_each_sensor_sees_only_its_own_direction(sensor):
    sx, sy, a = _sensor(sensor)
    post = {
        "shape": "cylinder",
        "x": sx + 0.035 * math.cos(a),
        "y": sy + 0.035 * math.sin(a),
        "radius": 0.01,
    }
    values, _ = make_world(obstacles=[post]).proximity()
    assert values[sensor] > 250
    for other in range(8):
        gap = abs(
            math.remainder(math.radians(POINTING_DEG[other] - POINTING_DEG[sensor]), 2 * math.pi)
        )
        if gap > math.radians(40):
            assert values[other] == 30, f"sensor {other} sees an object in front of sensor {sensor}"


def test_noise_is_seeded_and_scans_follow_the_sensor_period():
    def readings(seed):
        w = make_world(
            seed=seed,
            ir={"noise": 0.05, "background_noise": 4.0, "background": [20, 50]},
            obstacles=[{"shape": "box", "x": 0.56, "y": 0.5, "length": 0.02, "width": 0.3}],
        )
        out = []
        for _ in range(10):
            w.step(Commands(), 0.02)
            out.append(w.proximity()[0])
        return out

    a, b, c = readings(1), readings(1), readings(2)
    assert a == b
    assert a != c
    assert len({tuple(r) for r in a}) > 1  # noise changes from scan to scan

    w = make_world(ir={"noise": 0.05, "period": 0.02})
    first = w.scan()
    w.step(Commands(), 0.005)
    assert w.scan() is first  # within the sensor period: no new raycast
    w.step(Commands(), 0.015)
    assert w.scan() is not first
