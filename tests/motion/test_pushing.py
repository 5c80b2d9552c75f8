"""Bricks close to the robot and near walls, a ground spot passed to the side: motion core rules."""

from __future__ import annotations

import math

from nad.bus_schemas import Detection, Detections, Odometry, Proximity
from nad.bus_schemas.perception import AHEAD_DISTANCE
from nad.services.motion import MotionCore
from nad.services.motion.config import MotionConfig
from tests.helpers.messages import seen_brick, seen_ground, seen_target
from tests.motion.kinematic_world import DT, HEADER, SENSOR_ANGLES, behaviors, gripper

PUSHING = gripper(arm=1.0, opening=1.0, present=True)
BRICK_READING = 800  # the pushed brick, right in front of the -10 deg sensor
BACKGROUND = 30


def _proximity(**readings: int) -> Proximity:
    """IR readings by sensor index (``s3=800``); every other sensor reads background."""
    values = [readings.get(f"s{i}", BACKGROUND) for i in range(len(SENSOR_ANGLES))]
    return Proximity(header=HEADER, values=values, angles=SENSOR_ANGLES)


def _turn_rates(
    prox: Proximity,
    labels: tuple[str, ...],
    ticks: int = 20,
    grip=PUSHING,
    core: MotionCore | None = None,
) -> list[float]:
    core = core or MotionCore()
    active = behaviors(*labels, target="red", ground="lightblue")
    return [
        core.step(dt=DT, behaviors=active, proximity=prox, gripper=grip).state.heading_rate
        for _ in range(ticks)
    ]


def test_a_pushing_search_turns_away_from_a_wall_on_its_side():
    labels = ("searchGround", "exploreGround")
    # The search turns counter-clockwise (left) by default ...
    assert _turn_rates(_proximity(s3=BRICK_READING), labels)[-1] > 0.1
    # ... but a wall seen on the left (90 deg sensor, ~50 mm) with a brick between the fingers
    # would take the brick into it: the search turns right instead.
    assert _turn_rates(_proximity(s0=150, s3=BRICK_READING), labels)[-1] < -0.1
    # Without a brick the same wall does not change the sweep.
    assert _turn_rates(_proximity(s0=150), labels, grip=gripper(arm=0.0))[-1] > 0.1
    # Walls on both sides: no side is better, the default stays.
    assert _turn_rates(_proximity(s0=150, s5=150, s3=BRICK_READING), labels)[-1] > 0.1


def test_a_pushed_brick_with_a_wall_just_beyond_it_turns_without_driving_on():
    labels = ("searchGround", "exploreGround")
    core = MotionCore()
    active = behaviors(*labels, target="red", ground="lightblue")
    free = [
        core.step(dt=DT, behaviors=active, proximity=_proximity(s3=BRICK_READING), gripper=PUSHING)
        for _ in range(30)
    ]
    assert free[-1].state.speed > 0.005  # the pushing turn drives on an arc
    # The 10 deg sensor sees past the brick to a wall ~70 mm from the body (the same reading
    # all along, which the wedge watch would take for a wedge: off here, this is the arc rule).
    core = MotionCore(MotionConfig(wedge_turns=False))
    walled = [
        core.step(
            dt=DT, behaviors=active, gripper=PUSHING, proximity=_proximity(s2=112, s3=BRICK_READING)
        )
        for _ in range(30)
    ]
    assert abs(walled[-1].state.heading_rate) > 0.1 and walled[-1].state.speed < 0.001


def _ground(ahead: bool) -> Detections:
    det = seen_ground("lightblue", distance=0.09, ahead=ahead)
    return Detections(header=HEADER, image_stamp=0, detections=[det], ground_color="lightblue")


def _at(x: float, y: float, theta: float) -> Odometry:
    """Odometry of the robot standing at (x, y, theta)."""
    return Odometry(header=HEADER, x=x, y=y, theta=theta, left=0.0, right=0.0, v=0.0, omega=0.0)


def _drive_until_spot(core: MotionCore, step) -> None:
    """``step(x)`` along +x, 4 mm a tick, until ``core`` has taken a ground spot."""
    x = 0.0
    while core._ground_spot is None:
        step(x)
        x += 0.004


def test_a_ground_spot_passed_to_the_side_is_replaced_by_the_strip_ahead():
    core = MotionCore()
    active = behaviors("approachGround", target=None, ground="lightblue")

    def step(x: float, y: float, theta: float):
        odo = _at(x, y, theta)
        return core.step(dt=DT, behaviors=active, odometry=odo, detections=_ground(True))

    # Driving straight along +x with the ground ahead: after ground_run the floor the strip
    # covered, spot_inset behind its newest row (0.13 m ahead), becomes the spot.
    _drive_until_spot(core, lambda x: step(x, 0.0, 0.0))
    first = core._ground_spot
    assert math.isclose(first[1], 0.0, abs_tol=1e-9)
    # The robot arrives level with the spot but 25 mm to its side (heading drifted, a wall):
    # beyond the 20 mm to each side the strip saw.
    out = step(first[0] - core.config.grasp_x, -0.025, 0.0)
    assert not out.state.ground_reached
    # It cannot move sideways: with the ground still ahead, the spot moves to the strip ahead.
    second = core._ground_spot
    assert second != first and math.isclose(second[1], -0.025, abs_tol=1e-9)
    inset = AHEAD_DISTANCE - core.config.spot_inset  # the newest row may be the patch's edge
    assert 0 < core.config.spot_inset <= core.config.ground_run
    assert math.isclose(second[0] - (first[0] - core.config.grasp_x), inset, abs_tol=1e-9)


def test_a_target_close_and_off_the_sensor_axis_is_not_taken_for_an_obstacle():
    from nad.services.motion.config import MotionConfig
    from nad.services.motion.obstacles import Obstacle, unmask

    c = MotionConfig()
    # The target 85 mm away, 37 deg to the left; the 45 deg sensor reads its near face 20 mm
    # from the body. The sensor's axis point lies over 30 mm from the brick's centre, but the
    # brick is inside the sensor's cone at the measured range: it is the target.
    target = (0.085 * math.cos(0.65), 0.085 * math.sin(0.65))
    seen = Obstacle(sensor=1, direction=math.radians(45), clearance=0.020)
    assert unmask([seen], [target], c) == []
    # The same reading with the target 60 mm further away is something else.
    far = (0.145 * math.cos(0.65), 0.145 * math.sin(0.65))
    assert unmask([seen], [far], c) == [seen]
    # And a hit on the other side is never the target.
    other = Obstacle(sensor=4, direction=math.radians(-45), clearance=0.020)
    assert unmask([other], [target], c) == [other]


def _view(*dets: Detection) -> Detections:
    return Detections(
        header=HEADER,
        image_stamp=0,
        detections=list(dets),
        ground_color="lightblue",
        target_color="red",
    )


def _brick(color: str, angle: float, distance: float) -> Detection:
    return seen_brick(color, angle=angle, distance=distance)


def test_another_brick_in_view_is_steered_around_while_pushing():
    # Pushing toward the ground straight ahead; a green brick 0.12 m ahead, a little left.
    patch = seen_ground("lightblue", distance=0.5)
    frame = _view(patch, _brick("green", 0.1, 0.12))
    active = behaviors("approachGround", "avoidObstaclesGround", target="red", ground="lightblue")

    def rate(grip, prox) -> float:
        core = MotionCore()
        return [
            core.step(
                dt=DT, behaviors=active, detections=frame, gripper=grip, proximity=prox
            ).state.heading_rate
            for _ in range(5)
        ][-1]

    assert rate(PUSHING, _proximity(s3=BRICK_READING)) < -0.1  # away from it, to the right
    # Without a brick between the fingers the IR sees such a brick itself: vision adds nothing.
    assert abs(rate(gripper(arm=0.0), _proximity())) < 1e-6


def test_stall_watch_sees_a_driven_robot_whose_view_does_not_change():
    from nad.services.motion.stall import StallWatch, landmarks

    def run(views, command) -> bool:
        watch = StallWatch(1.0, 0.01, 0.004, 0.3, 0.02)
        t, stalled = 0.0, False
        for view in views:
            stalled |= watch.update(t, view, command, DT)
            t += DT
        return stalled

    still = landmarks([_brick("green", 0.3, 0.4)], "red")
    assert run([still] * 30, (0.1, 0.0))  # driving, nothing moves in view: stuck
    assert not run([still] * 30, (0.0, 0.0))  # at rest, a still view is expected
    moving = [landmarks([_brick("green", 0.3, 0.4 - 0.0045 * k)], "red") for k in range(30)]
    assert not run(moving, (0.1, 0.0))
    # The brick in the gripper (the target's colour) and nothing in view tell nothing.
    assert landmarks([_brick("red", 0.0, 0.06)], "red") == {}
    assert not run([{}] * 30, (0.1, 0.0))


def _stalled(grip, prox: Proximity) -> tuple[MotionCore, list[float]]:
    """40 ticks of approaching the ground with the same frame every tick (the wheels turn, the
    robot does not move): the core and its speed per tick."""
    core = MotionCore()
    active = behaviors("approachGround", "avoidObstaclesGround", target="red", ground="lightblue")
    view = _view(seen_ground("lightblue", distance=0.4))
    speeds = [
        core.step(
            dt=DT, behaviors=active, detections=view, gripper=grip, proximity=prox
        ).state.speed
        for _ in range(40)
    ]
    return core, speeds


def test_a_pushing_robot_that_stalls_backs_off_and_remembers_the_obstacle():
    core, speeds = _stalled(PUSHING, _proximity(s3=BRICK_READING))
    assert max(speeds[:20]) > 0.02 and min(speeds[20:]) < 0.0  # drove, then backed off
    assert len(core._felt.points) >= 1


def test_a_carrying_robot_that_stalls_backs_off_and_remembers_the_obstacle():
    """A brick carried up in the closed fingers, pressed against a post the IR reads only as
    background (dark, or thin below the sensors): the view stands still while the wheels are
    driven, so the robot backs off and keeps the post as an obstacle, as when pushing."""
    core, speeds = _stalled(gripper(arm=0.0, opening=0.4, present=True), _proximity())
    assert max(speeds[:20]) > 0.02 and min(speeds[20:]) < 0.0  # drove, then backed off
    assert len(core._felt.points) >= 1
    # with nothing in the fingers the stall is the wheels' own business (no brick to free)
    empty, speeds = _stalled(gripper(), _proximity())
    assert min(speeds) >= 0.0 and not empty._felt.points


def _target_at_bottom(distance: float = 0.073) -> Detections:
    """The red target straight ahead, cut by the image's bottom edge (vision gives a bound)."""
    det = seen_target("red", distance=distance, at_bottom=True)
    return Detections(header=HEADER, image_stamp=0, detections=[det], target_color="red")


def _approach(readings: list[int]) -> list[bool]:
    """target_reached per tick while approaching the target at the image bottom, the two front
    sensors reading ``readings[k]`` at tick k (arm up, nothing between the fingers)."""
    core = MotionCore()
    active = behaviors("approachTarget", target="red")
    far = seen_target("red", distance=0.2)
    core.step(
        dt=DT,
        behaviors=active,
        detections=Detections(header=HEADER, image_stamp=0, detections=[far], target_color="red"),
    )
    return [
        core.step(
            dt=DT,
            behaviors=active,
            detections=_target_at_bottom(),
            gripper=gripper(arm=0.0),
            proximity=_proximity(s2=r, s3=r),
        ).state.target_reached
        for r in readings
    ]


def test_a_dark_target_that_does_not_come_closer_while_driven_at_is_touching_and_reached():
    # A dark brick at the robot's front reads ~300, which the white-paper curve puts ~28 mm
    # away: its near face beyond the grasp point's tolerance. Driven at for a stall window
    # with no rise in the reading, it touches the robot: reached.
    steady = _approach([300] * 60)
    assert not steady[0] and steady[-1]
    # A target that keeps coming closer (the reading rising) is not taken for touching.
    rising = _approach(
        [150 + 2 * k for k in range(60)]
    )  # 50 mm -> 35 mm by the curve: not there yet
    assert not any(rising[:40])


def _ground_and_pushed_brick(offset_angle: float) -> Detections:
    """The ground ahead and the pushed red brick at the image bottom, ``offset_angle`` left."""
    brick = seen_target("red", angle=offset_angle, distance=0.075, at_bottom=True)
    ground = _ground(True).detections[0]
    return _view(brick, ground)


def test_a_pushed_brick_off_the_gripper_axis_is_put_on_the_spot_not_the_axis():
    """Open fingers leave a pushed brick room to the side: the ground is reached when the
    brick's centre, measured from its image angle, is on the spot seen to be ground."""
    c = MotionCore().config
    offset = 0.012  # the brick 12 mm left of the axis
    angle = math.atan(offset / (c.grasp_x - c.camera_forward))

    def arrive(lateral: float) -> bool:
        core = MotionCore()
        active = behaviors("approachGround", target="red", ground="lightblue")

        def step(x: float, y: float):
            odo = _at(x, y, 0.0)
            return core.step(
                dt=DT,
                behaviors=active,
                odometry=odo,
                gripper=PUSHING,
                detections=_ground_and_pushed_brick(angle),
            )

        _drive_until_spot(core, lambda x: step(x, 0.0))
        assert math.isclose(core._pushed_offset, offset, rel_tol=1e-6)
        spot = core._ground_spot
        return step(spot[0] - c.grasp_x, lateral).state.ground_reached

    # The strip saw 20 mm to each side as ground; the brick's centre must be on it (15 mm and a
    # margin), wherever the gripper's axis is.
    assert not arrive(0.008)  # the axis 8 mm beside the spot puts the brick 20 mm beside it
    assert arrive(-offset)  # the brick's centre on the spot
    assert arrive(0.0)  # the axis on the spot: the brick 12 mm along the strip, on it


def _pushed_brick_flanked_by_ground(under: bool, bottom: float) -> Detections:
    brick = seen_target("red", angle=0.0, distance=0.074, at_bottom=True)
    ground = seen_ground(
        "lightblue", angle=0.0, distance=bottom, at_bottom=True, ahead=False, under=under
    )
    return _view(brick, ground)


def test_a_pushed_brick_flanked_by_ground_is_inside_though_the_strip_ahead_is_not():
    """The patch ends at a wall just beyond the brick: the strip ahead is never ground, but the
    ground on both sides of the brick on the image's bottom row puts the floor under it inside.
    The spot is that row's floor point: reached once the brick's centre is on it."""
    c = MotionCore().config
    bottom = 0.074  # the bottom row's floor, 14 mm beyond the grasp point (camera tilt 0.45)

    def run(under: bool, frames: int) -> tuple[MotionCore, list]:
        core = MotionCore()
        active = behaviors("approachGround", target="red", ground="lightblue")
        odo = _at(0.0, 0.0, 0.0)
        flags = [False] + [under] * frames  # the first frame finds the ground's colour
        outs = [
            core.step(
                dt=DT,
                behaviors=active,
                odometry=odo,
                gripper=PUSHING,
                detections=_pushed_brick_flanked_by_ground(flag, bottom),
            )
            for flag in flags
        ]
        return core, outs

    core, _ = run(False, 20)
    assert core._ground_spot is None  # neither ahead nor under: no spot, the approach goes on
    core, outs = run(True, c.under_frames - 1)
    assert core._ground_spot is None  # one frame short: a flicker of noise is not enough
    core, outs = run(True, c.under_frames)
    assert core._ground_spot is not None and math.isclose(core._ground_spot[0], bottom)
    assert not outs[-1].state.ground_reached and outs[-1].state.speed >= 0  # on to the spot
    odo = _at(bottom - c.grasp_x, 0.0, 0.0)
    active = behaviors("approachGround", target="red", ground="lightblue")
    assert core.step(dt=DT, behaviors=active, odometry=odo, gripper=PUSHING).state.ground_reached


def test_ground_under_counts_only_for_a_pushed_brick():
    core = MotionCore()
    active = behaviors("approachGround", target="red", ground="lightblue")
    for _ in range(10):  # fingers closed and raised (carrying): the flanks are not the brick's
        core.step(
            dt=DT,
            behaviors=active,
            gripper=gripper(arm=0.0, opening=0.5, present=True),
            detections=_pushed_brick_flanked_by_ground(True, 0.074),
        )
    assert core._ground_spot is None


def test_a_spot_is_measured_in_the_heading_it_was_seen_with():
    """The strip ahead saw a segment of ground across the heading of that moment. After a turn
    (pushed off by a wall), a brick's centre on that segment is on the ground; one as far off
    but along the old heading, beyond the segment, is not."""
    c = MotionCore().config

    def reached_at(dx: float, dy: float, theta: float) -> bool:
        core = MotionCore()
        active = behaviors("approachGround", target=None, ground="lightblue")

        def step(x, y, th, ground=True):
            odo = _at(x, y, th)
            return core.step(dt=DT, behaviors=active, odometry=odo, detections=_ground(ground))

        _drive_until_spot(core, lambda x: step(x, 0.0, 0.0))
        sx, sy = core._ground_spot
        # put the grasp point at spot + (dx, dy) (odometry frame), the robot turned by theta
        gx, gy = sx + dx, sy + dy
        return step(
            gx - c.grasp_x * math.cos(theta), gy - c.grasp_x * math.sin(theta), theta, ground=False
        ).state.ground_reached

    turn = math.radians(30)
    assert reached_at(0.0, 0.012, turn)  # 12 mm along the seen segment: on the ground
    assert not reached_at(0.012, 0.0, turn)  # 12 mm beyond it along the old heading: not seen
    assert not reached_at(0.0, 0.025, turn)  # past the segment's end (20 mm)


def _approach_blind(core: MotionCore, prox: Proximity, ticks: int) -> list[tuple[float, float]]:
    active = behaviors("approachGround", "avoidObstaclesGround", target="red", ground="lightblue")
    return [
        core.step(dt=DT, behaviors=active, proximity=prox, gripper=PUSHING).wheels
        for _ in range(ticks)
    ]


def _ground_once(core: MotionCore) -> None:
    """One sighting of the ground 0.6 m straight ahead (then it is never seen again)."""
    seen = Detections(
        header=HEADER,
        image_stamp=0,
        detections=[seen_ground("lightblue", angle=0.0, distance=0.6)],
        ground_color="lightblue",
    )
    active = behaviors("approachGround", "avoidObstaclesGround", target="red", ground="lightblue")
    core.step(dt=DT, behaviors=active, detections=seen, proximity=_proximity(s3=BRICK_READING))
    assert core.tracks["ground"].aim is not None


def test_a_blind_pushing_approach_wedged_at_a_wall_drops_its_estimate_and_searches():
    """The ground seen once 0.6 m ahead (a false sighting, or odometry drifted by the slip),
    then approached by dead reckoning with a brick pushed into a wall: odometry (here the
    core's own commands) counts on, the IR sensors beside the brick read the same. The robot
    backs off, the estimate is dropped and the approach turns on the spot to find the ground."""
    wedged = MotionCore()
    _ground_once(wedged)
    walled = _proximity(s2=160, s3=BRICK_READING, s4=110)  # the wall beside the brick, still
    wheels = _approach_blind(wedged, walled, 120)
    backing = [k for k, (left, right) in enumerate(wheels) if left < 0 and right < 0]
    assert backing and wedged.tracks["ground"].aim is None and "ground" in wedged._lost
    after = _approach_blind(wedged, _proximity(s3=BRICK_READING), 200)
    assert any(abs(right - left) > 1e-3 for left, right in after[40:])  # turning to look
    assert wedged.step(dt=DT).state.ground_distance == -1.0  # no estimate is reported
    # Seen again: the approach goes on to the new sighting (the search is over).
    _ground_once(wedged)
    assert not wedged._lost and "ground" not in wedged._explore_attractor
    # The same approach over open floor (only the brick in view of the IR) is no wedge.
    free = MotionCore()
    _ground_once(free)
    drive = _approach_blind(free, _proximity(s3=BRICK_READING), 120)
    assert all(left >= 0 and right >= 0 for left, right in drive)
    assert free.tracks["ground"].aim is not None


def test_a_pushing_turn_whose_ir_view_does_not_change_backs_off():
    """With wedge_turns on (the default), turning
    with the brick pressed into a wall: the 45 deg sensors read the wall the same for a whole
    stall window while the commands turn, so the robot is wedged: it backs off (straight, no
    turn). Over open floor (only the brick in view of the IR) it turns on; off, it turns on."""
    active = behaviors("searchGround", "exploreGround", target="red", ground="lightblue")

    def wheels(prox: Proximity, ticks: int) -> list[tuple[float, float]]:
        core = MotionCore(MotionConfig(wedge_turns=True))
        return [
            core.step(dt=DT, behaviors=active, proximity=prox, gripper=PUSHING).wheels
            for _ in range(ticks)
        ]

    wedged = wheels(_proximity(s1=104, s3=BRICK_READING, s4=100), 60)
    assert any(left < 0 and right < 0 for left, right in wedged)
    free = wheels(_proximity(s3=BRICK_READING), 60)
    assert all(left >= 0 or right >= 0 for left, right in free)
    off = MotionCore(MotionConfig(wedge_turns=False))
    walled = _proximity(s1=104, s3=BRICK_READING, s4=100)
    kept = [
        off.step(dt=DT, behaviors=active, proximity=walled, gripper=PUSHING).wheels
        for _ in range(60)
    ]
    assert all(left >= 0 or right >= 0 for left, right in kept)


def test_background_readings_beside_a_pushing_turn_are_no_wedge():
    """Ambient light lifts background readings just above the IR floor: the curve gives them
    its far end, the same clearance at every reading. They do not make a free turn a wedge."""
    active = behaviors("searchGround", "exploreGround", target="red", ground="lightblue")
    core = MotionCore(MotionConfig(wedge_turns=True))
    lit = _proximity(s0=75, s1=76, s3=BRICK_READING, s4=74, s5=78)
    wheels = [
        core.step(dt=DT, behaviors=active, proximity=lit, gripper=PUSHING).wheels for _ in range(60)
    ]
    assert all(left >= 0 or right >= 0 for left, right in wheels)


def _wall_south(core: MotionCore, reading: int = 190) -> Proximity:
    """The IR view of a wall south of the robot (odometry frame; about 40 mm from the body),
    seen by each sensor whose axis points within 0.35 rad of due south; the pushed brick in
    front of the -10 deg sensor."""
    values = [BACKGROUND] * len(SENSOR_ANGLES)
    for i, angle in enumerate(SENSOR_ANGLES):
        off = math.remainder(core.pose.theta + angle + math.pi / 2, 2 * math.pi)
        if abs(off) <= 0.35:
            values[i] = reading
    values[3] = max(values[3], BRICK_READING)
    return Proximity(header=HEADER, values=values, angles=SENSOR_ANGLES)


def _wall_search(
    config: MotionConfig, ticks: int = 900, lost: bool = True
) -> tuple[MotionCore, list[float]]:
    """A pushing search beside a wall to the south (``lost``: the brick slipped out here once
    before): the headings at which a wander began."""
    core = MotionCore(config)
    active = behaviors("searchGround", "exploreGround", target="red", ground="lightblue")
    if lost:
        for grip in (PUSHING, gripper(arm=1.0, opening=1.0, present=False)):
            core.step(dt=DT, behaviors=active, proximity=_wall_south(core), gripper=grip)
    starts, wandering = [], False
    for _ in range(ticks):
        core.step(dt=DT, behaviors=active, proximity=_wall_south(core), gripper=PUSHING)
        now = core._wandering()
        if now and not wandering:
            starts.append(core._explore_attractor["ground"].heading)
        wandering = now
    return core, starts


def test_a_pushing_search_turning_beside_a_wall_leaves_it_straight_into_the_open():
    # Turning with the brick at a wall sweeps it into the wall until it slips out (and the next
    # search turns at the same wall): where a brick slipped out before, once the robot faces
    # away from the wall, it pushes the brick straight on, north, and turns again there.
    core, starts = _wall_search(MotionConfig(memory=False), ticks=300)
    assert starts, "the search never left the wall"
    assert math.cos(math.remainder(starts[0] - math.pi / 2, 2 * math.pi)) > math.cos(0.5)
    assert core.config.push_leave_travel == 0.3
    # Off: the turn goes on beside the wall (no wander before its full turn, ~22 s).
    _, none = _wall_search(MotionConfig(memory=False, push_leave_wall=False), ticks=300)
    assert none == []
    # No brick slipped out here yet: the turn is tried first (push_leave_after_loss).
    _, first = _wall_search(MotionConfig(memory=False), ticks=300, lost=False)
    assert first == []


def test_a_wall_seen_elsewhere_is_not_left_from_here():
    # The wall was seen farther than push_leave_radius from here: it is forgotten.
    core = MotionCore(MotionConfig(push_leave_radius=0.05))
    core._wall_seen = (0.5, 0.0, -math.pi / 2)  # 0.5 m away
    active = behaviors("searchGround", "exploreGround", target="red", ground="lightblue")
    core.step(dt=DT, behaviors=active, proximity=_proximity(s3=BRICK_READING), gripper=PUSHING)
    assert core._wall_seen is None and not core._wandering()
