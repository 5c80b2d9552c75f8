"""The simulator's short cuts give what the long way gives: the IR scan's skipped sensors,
the substeps of a settled tick, and frames shared read-only."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nad.services.camera.core import camera_image, frame_bytes, frozen
from nad.sim.ir import MAX_RANGE
from nad.sim.world import Commands, World


def _world() -> World:
    return World.from_scenario("task1a")


def _every_ray(world: World) -> list[float | None]:
    """Each ray's hit distance by pymunk's own query, none skipped."""
    u = world.units[0]
    body, out = u.drive.body, []
    c, s = math.cos(body.angle), math.sin(body.angle)
    for mx, my, cone, *_ in u.ir._sensors:
        sx = body.position.x + c * mx - s * my
        sy = body.position.y + s * mx + c * my
        for ang, _ in cone:
            a = ang + body.angle
            end = (sx + math.cos(a) * MAX_RANGE, sy + math.sin(a) * MAX_RANGE)
            hit = world.space.segment_query_first((sx, sy), end, 0.0, u.filters.ir_query)
            out.append(None if hit is None else hit.alpha * MAX_RANGE)
    return out


def test_the_scan_finds_every_hit_the_unskipped_rays_find():
    world, rng = _world(), np.random.default_rng(3)
    body, hits = world.units[0].drive.body, 0
    for _ in range(300):  # all over the arena, walls, obstacles and bricks in reach
        body.position = tuple(rng.uniform(0.04, 0.96, 2))
        body.angle = rng.uniform(-math.pi, math.pi)
        world.space.reindex_shapes_for_body(body)
        scan = world.units[0].ir.scan(world.space, body, world.units[0].filters.ir_query)
        expected = _every_ray(world)
        got = [scan.cast.hits.get(k) for k in range(len(expected))]
        assert got == expected
        hits += sum(d is not None for d in got)
    assert hits > 100  # the poses did put things in the rays' way


def _drive(world: World, ticks: int) -> list[tuple]:
    out = []
    for t in range(ticks):
        left = 0.05 if t < ticks // 2 else -0.03
        world.step(Commands(left=left, right=0.04, arm=0.0 if t == 5 else None), 0.045)
        p = world.robot.body.position
        out.append((p.x, p.y, world.robot.body.angle, tuple(world.robot.pulses)))
    return out


def test_settled_substeps_step_as_the_general_loop_does(monkeypatch):
    fast = _drive(_world(), 60)
    slow_world = _world()
    # every substep through the loop that runs grippers and movers too
    monkeypatch.setattr(type(slow_world.movers), "__bool__", lambda self: True)
    assert _drive(slow_world, 60) == fast


def test_a_frame_is_shared_read_only_and_published_as_its_own_bytes():
    world = _world()
    frame = world.camera_frame(copy=False)
    assert not frame.image.flags.writeable
    with pytest.raises(ValueError):
        frame.image.flags.writeable = True
    data = frame_bytes(frame.image)
    assert data is not None and data == frame.image.tobytes()
    msg = camera_image(frame.image, 0, frame.model)
    assert msg.data.obj is data  # no copy
    copied = world.camera_frame()  # the default: the caller's own, writable
    copied.image[:] = 0
    assert not np.array_equal(world.camera_frame(copy=False).image, copied.image)


def test_frozen_copies_anything_but_a_whole_bytes_view():
    a = np.arange(24, dtype=np.uint8).reshape(2, 4, 3)
    f = frozen(a)
    assert np.array_equal(f, a) and frozen(f) is f
    assert frame_bytes(a) is None and frame_bytes(f[1:]) is None
    assert bytes(camera_image(a, 0, World.from_scenario("task1a").cam.model).data) == a.tobytes()
