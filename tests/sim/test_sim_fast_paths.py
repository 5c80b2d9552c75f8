"""The simulator's short cuts give what the long way gives: the IR scan's skipped sensors,
the substeps of a settled tick, frames shared read-only, the camera's clipped polygons and
kept scenes, and an ideal scan's counts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nad.services.camera.core import camera_image, frame_bytes, frozen
from nad.sim.camera import NEAR, SCALE, clip_near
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


def _batch_points(cam, rows: np.ndarray) -> np.ndarray:
    """The camera's batch projection of camera-frame vertices to sub-pixel points (numpy)."""
    fxy, cxy = cam.k
    z = rows[:, 2]
    pix = rows[:, :2] / np.where(z > NEAR, z, NEAR)[:, None] * fxy + cxy
    return np.rint(np.clip(pix, -1e6, 1e6) * SCALE).astype(np.int32)


def test_a_clipped_polygon_keeps_its_batch_points_and_projects_the_new_ones_as_the_batch():
    """``Camera._clipped`` against the long way: :func:`clip_near`, then every vertex it
    leaves through the batch projection (the kept ones and the ones on the near plane)."""
    cam, rng, clipped = _world().cam, np.random.default_rng(11), 0
    for _ in range(3000):
        k = int(rng.integers(3, 9))
        rows = rng.normal(0.0, 0.3, (k, 3))
        rows[:, 2] = rng.uniform(-0.2, 0.3, k) * rng.choice([1.0, 1e-2, 1e-5], k)
        expected = clip_near(rows)
        got = cam._clipped(rows.tolist(), _batch_points(cam, rows).tolist())
        if len(expected) < 3:
            assert got is None
            continue
        assert got is not None and got.dtype == np.int32
        assert np.array_equal(got, _batch_points(cam, expected))
        clipped += len(expected) != k or bool((rows[:, 2] < NEAR).any())
    assert clipped > 1000  # most polygons did reach behind the near plane


def test_frames_of_kept_scenes_are_the_frames_a_new_camera_draws():
    """A camera that keeps the prisms of what stands where draws, pose after pose and with
    bricks, robots and movers moving in between, what a camera drawing each frame first does."""
    world, rng = World.from_scenario("duo"), np.random.default_rng(5)
    bricks = world.visible_bricks()
    square = np.array([[-0.03, -0.03], [0.03, -0.03], [0.03, 0.03], [-0.03, 0.03]])
    kept = world.cam
    for i in range(200):
        if i % 9 == 0:  # a brick moved
            j = int(rng.integers(len(bricks)))
            name, x, y, theta, size, color = bricks[j]
            bricks[j] = (name, x + rng.normal(0, 0.02), y, theta + 0.1, size, color)
        robots = [(0.3 + 0.1 * (i % 4), 0.5, 0.2 * (i % 3))] if i % 2 else []
        movers = [(square + (0.2 + 0.05 * (i % 5), 0.7), 0.06)] if i % 3 == 0 else []
        pose = (rng.uniform(0.05, 0.95), rng.uniform(0.05, 0.95), rng.uniform(-math.pi, math.pi))
        fresh = World.from_scenario("duo").cam
        assert np.array_equal(
            kept.render(*pose, bricks, robots, movers), fresh.render(*pose, bricks, robots, movers)
        )


def test_ideal_ir_counts_are_the_clamped_rounded_max_of_signal_and_background():
    """``IRArray._values`` (ideal sensors) against the nested max / round / min it spells out,
    on the same noise draws, for signals and backgrounds below, inside and above the counts'
    range. The twin draws 16 a call, as the sensors once did: ``_values`` draws many scans'
    noise at a time, and 2000 calls cross many of its batches."""
    ir, rng = _world().units[0].ir, np.random.default_rng(17)
    assert not ir.realistic
    ir._background = [-40.0, -3.0, 0.0, 2.0, 30.0, 45.0, 1020.0, 1030.0]  # below 0 and above 1023
    twin = np.random.default_rng()
    twin.bit_generator.state = ir.rng.bit_generator.state  # before the first scan's draws
    ends = {0: 0, 1023: 0}
    for _ in range(2000):
        signal = rng.choice([0.0, 1.0, 1100.0, -5.0], 8) * rng.uniform(0, 1.2, 8)
        got = ir._values(signal.tolist())
        draws = twin.standard_normal(16).tolist()
        expected = [
            int(
                min(
                    1023,
                    max(
                        0,
                        round(
                            max(
                                float(signal[i]) * (1.0 + ir.spec.noise * draws[i]),
                                ir._background[i] + ir.spec.background_noise * draws[8 + i],
                            )
                        ),
                    ),
                )
            )
            for i in range(8)
        ]
        assert got == expected and all(type(v) is int for v in got)
        for v in got:
            ends[v] = ends.get(v, 0) + 1
    assert ends[0] > 100 and ends[1023] > 100  # both ends of the range were reached
