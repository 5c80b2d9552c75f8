"""Closed-loop behaviour of the motion core in a tiny kinematic world."""

from __future__ import annotations

import math

import pytest

from nad.services.motion import MotionConfig, MotionCore
from tests.motion.kinematic_world import DT, Circle, World, behaviors, gripper

APPROACH = ("pursueTarget", "approachTarget", "avoidObstaclesTarget")


def _run(world: World, labels, ticks: int, core: MotionCore | None = None, until=None):
    """Step core and world together; returns (core, outputs, visible flags). The world's path
    is left in ``world.path``."""
    core = core or MotionCore()
    active = behaviors(*labels)
    outputs, visible = [], []
    world.path = []
    for _ in range(ticks):
        seen = world.detections()
        visible.append(seen.detections[0].visible)
        out = core.step(
            dt=DT,
            behaviors=active,
            detections=seen,
            proximity=world.proximity(),
            odometry=world.odometry(),
            gripper=gripper(),
        )
        world.drive(*out.wheels)
        world.path.append((world.x, world.y))
        outputs.append(out)
        if until is not None and until(out):
            break
    return core, outputs, visible


def test_heading_converges_to_a_target_at_40_degrees():
    angle = math.radians(40)
    world = World(brick=(0.25 * math.cos(angle), 0.25 * math.sin(angle)), half_fov=math.radians(60))
    _, outputs, _ = _run(world, ["pursueTarget"], ticks=90)  # 4 s
    # Heading error shrinks monotonically (an attractor, no overshoot) and ends near zero.
    errors = [abs(math.atan2(*reversed(world.brick_relative())))]
    assert math.degrees(errors[0]) < 1.0
    rates = [o.state.heading_rate for o in outputs]
    assert rates[0] > 1.0  # turns left, toward +40 deg, fast at first
    assert all(r >= -1e-9 for r in rates)
    assert abs(rates[-1]) < 0.02
    # Pursuit alone turns on the spot.
    assert math.hypot(world.x, world.y) < 1e-6
    assert world.theta == pytest.approx(angle, abs=math.radians(1.0))
    assert all(abs(o.state.heading_rate) <= 2.0 + 1e-9 for o in outputs)


@pytest.mark.parametrize("offset", [0.0, 0.012, -0.02, 0.04])
def test_obstacle_between_robot_and_target_is_passed_without_contact(offset):
    # Obstacle on the straight line to the target (exactly on it for offset 0, where the
    # symmetric repellers cancel and only the tie-break decides the side).
    world = World(obstacles=[Circle(0.25, offset, 0.03)], brick=(0.55, 0.0))
    _, outputs, _ = _run(
        world, APPROACH, ticks=600, until=lambda o: o.state.target_reached and o.state.speed < 1e-3
    )
    assert outputs[-1].state.target_reached
    assert world.min_clearance > 0.008, f"came within {world.min_clearance * 1000:.1f} mm"
    bx, by = world.brick_relative()
    assert bx == pytest.approx(0.060, abs=0.012) and abs(by) < 0.012
    # It really went around: beside the obstacle its centre was more than a radius off its axis.
    beside = [y for x, y in world.path if abs(x - 0.25) < 0.01]
    assert beside and min(abs(y - offset) for y in beside) > 0.03 + 0.035


def test_without_avoidance_the_same_obstacle_is_hit():
    world = World(obstacles=[Circle(0.25, 0.0, 0.03)], brick=(0.55, 0.0))
    _run(world, ("pursueTarget", "approachTarget"), ticks=200)
    assert world.min_clearance < 0.0  # the repellers are what kept it off


def test_exploration_turns_on_the_spot_until_the_target_is_seen():
    angle = math.radians(150)
    world = World(brick=(0.2 * math.cos(angle), 0.2 * math.sin(angle)))
    core, outputs, visible = _run(world, ["exploreTarget"], ticks=150)
    first_seen = visible.index(True)
    assert first_seen > 10  # it had to turn about 120 deg first
    # Turning at a steady rate before, and counter-clockwise (explore_rate > 0).
    steady = [o.state.heading_rate for o in outputs[5:first_seen]]
    assert min(steady) > 0.5 * core.config.explore_rate
    # ...then it stops facing the target, still on the spot.
    assert abs(outputs[-1].state.heading_rate) < 0.02
    assert abs(math.atan2(*reversed(world.brick_relative()))) < math.radians(3)
    assert math.hypot(world.x, world.y) < 1e-6
    assert all(o.state.speed == 0.0 for o in outputs)


@pytest.mark.parametrize("memory", [False, True])
def test_exploration_turns_a_full_circle_then_looks_from_elsewhere(memory):
    world = World(brick=None)
    core = MotionCore(MotionConfig(memory=memory))
    core, outputs, _ = _run(world, ["exploreGround"], ticks=100, core=core)  # 4.5 s: on the spot
    if not memory:
        assert outputs[-1].state.heading_rate == pytest.approx(core.config.explore_rate, rel=0.05)
        assert abs(outputs[-1].state.speed) < 1e-9 and math.hypot(world.x, world.y) < 1e-6
    else:  # the memory ends the turn once the floor around has been looked at (most of a circle)
        assert world.theta > 1.5 * math.pi
    turned = world.theta
    core, outputs, _ = _run(world, ["exploreGround"], ticks=100, core=core)  # the circle ends
    assert turned + world.theta > 0  # (the world's theta is unwrapped)
    moved = math.hypot(world.x, world.y)
    if not memory:
        assert 0.1 < moved <= core.config.explore_travel + 0.01  # translated, then turns again
    else:  # it left before the full circle, and translated
        assert moved > 0.1
    assert outputs[-1].state.modes == ["explore:ground"]


def test_speed_reaches_zero_at_the_target():
    world = World(brick=(0.20, 0.03))
    _, outputs, _ = _run(world, ("pursueTarget", "approachTarget"), ticks=300)
    speeds = [o.state.speed for o in outputs]
    assert max(speeds) == pytest.approx(0.10, abs=0.01)  # cruises at the limit
    assert abs(speeds[-1]) < 1e-4 and all(abs(w) < 1e-3 for w in outputs[-1].wheels)
    bx, by = world.brick_relative()
    assert abs(bx - 0.060) <= 0.012 and abs(by) <= 0.012
    assert outputs[-1].state.target_reached
    assert outputs[-1].state.target_distance == pytest.approx(math.hypot(bx, by), abs=0.002)


def test_approach_uses_dead_reckoning_after_the_brick_leaves_the_view():
    world = World(brick=(0.30, -0.05))
    _, outputs, visible = _run(world, APPROACH, ticks=400, until=lambda o: o.state.target_reached)
    reached_at = len(outputs) - 1
    assert outputs[-1].state.target_reached
    last_seen = max(i for i, v in enumerate(visible) if v)
    # The last part of the approach was blind: the brick was below the camera's view.
    assert reached_at - last_seen >= 5
    # The blind estimate agrees with where the brick really is.
    bx, by = world.brick_relative()
    assert abs(bx - 0.060) <= 0.012 and abs(by) <= 0.012
    assert outputs[-1].state.target_distance == pytest.approx(math.hypot(bx, by), abs=0.003)
    # Reached is not claimed early, while the brick was still in view.
    assert not any(o.state.target_reached for o in outputs[: last_seen + 1])


def test_odometry_missing_core_dead_reckons_its_own_commands():
    world = World(brick=(0.25, 0.0))
    core = MotionCore()
    active = behaviors("pursueTarget", "approachTarget")
    core.step(dt=DT, behaviors=active, detections=world.detections())
    for _ in range(40):
        out = core.step(dt=DT)
        world.drive(*out.wheels)
    # With no odometry and no new frames, the estimate follows the core's own motion.
    assert out.state.target_distance == pytest.approx(math.hypot(*world.brick_relative()), abs=2e-3)
    assert out.state.target_distance < 0.2


def test_avoidance_masks_the_target_brick_itself():
    # Without masking the brick's own IR echo would cap the speed before the grasp point.
    world = World(brick=(0.25, 0.0), brick_in_ir=True)
    _, outputs, _ = _run(world, APPROACH, ticks=300, until=lambda o: o.state.target_reached)
    assert outputs[-1].state.target_reached
    assert max(world.proximity().values[2:4]) > 300  # the brick is right in front of the IR
    # (the repellers relaxed toward the target, approach.py, do it too: off here)
    masked_off = MotionConfig(mask_radius=1e-6, approach_walls=False)
    world = World(brick=(0.25, 0.0), brick_in_ir=True)
    _, outputs, _ = _run(world, APPROACH, ticks=300, core=MotionCore(masked_off))
    assert not any(o.state.target_reached for o in outputs)


def test_repellers_relaxed_toward_the_target_reach_a_brick_the_mask_misses():
    # A dark brick reads low: its hit point lies beyond it, outside the mask. The repellers in
    # the target's own direction, not nearer than its near face, are relaxed: it is reached.
    masked_off = MotionConfig(mask_radius=1e-6, approach_relax_target=True)
    world = World(brick=(0.25, 0.0), brick_in_ir=True)
    _, outputs, _ = _run(
        world,
        APPROACH,
        ticks=300,
        core=MotionCore(masked_off),
        until=lambda o: o.state.target_reached,
    )
    assert outputs[-1].state.target_reached
