"""The scene memory (services/motion/scene_memory.py) and its use by the search."""

from __future__ import annotations

import math

import msgspec
import numpy as np

from nad.bus_schemas import (
    UNSTAMPED,
    ActiveBehavior,
    Behaviors,
    Detection,
    Detections,
    Proximity,
    SceneMemoryState,
    encode,
    topic,
)
from nad.services.motion.config import MotionConfig
from nad.services.motion.core import MotionCore
from nad.services.motion.scene_memory import SceneMemory, camera_footprint
from nad.services.motion.tracking import Pose

DT = 0.045
NOTHING = Detections(header=UNSTAMPED, image_stamp=0, detections=[])


def _search(color: str = "green", step: int = 0) -> Behaviors:
    return Behaviors(
        header=UNSTAMPED,
        step=step,
        target_color=color,
        active=[ActiveBehavior(0, "searchTarget", 1.0), ActiveBehavior(1, "exploreTarget", 1.0)],
    )


def test_the_footprint_comes_from_the_camera_geometry():
    fp = camera_footprint()
    assert 0.03 < fp.near < fp.far < 0.5  # the default camera: floor 0.06-0.29 m ahead
    assert 0.4 < fp.half_angle < 0.7  # about half the 60 deg field of view, widened by the tilt


def test_the_floor_in_view_is_remembered_as_looked_at_and_nothing_else():
    memory = SceneMemory(MotionConfig())
    pose = Pose(0.3, -0.2, math.pi / 2)  # facing +y
    for _ in range(20):
        memory.look(pose, NOTHING, DT)
    ahead, behind, side = (
        memory.cell_of(0.3, -0.05),
        memory.cell_of(0.3, -0.35),
        memory.cell_of(0.1, -0.2),
    )
    assert memory.looked[ahead] > 0.95
    assert memory.looked[behind] == 0.0 and memory.looked[side] == 0.0


def test_the_looked_field_decays_with_its_time_constant():
    config = MotionConfig(memory_tau=20.0)
    memory = SceneMemory(config)
    pose = Pose()
    for _ in range(40):
        memory.look(pose, NOTHING, DT)
    cell = memory.cell_of(0.15, 0.0)
    start = memory.looked[cell]
    t = 0.0
    while memory.looked[cell] > start / math.e:
        memory.decay(DT)
        t += DT
    assert abs(t - config.memory_tau) <= 0.1 * config.memory_tau


def test_a_sighting_lands_on_the_floor_cell_from_pose_angle_and_distance():
    config = MotionConfig()
    memory = SceneMemory(config)
    pose = Pose(0.5, 0.2, math.pi / 2)
    angle, distance = 0.3, 0.4
    seen = Detections(
        header=UNSTAMPED,
        image_stamp=0,
        detections=[
            Detection(color="red", kind="object", visible=True, angle=angle, distance=distance)
        ],
    )
    memory.look(pose, seen, DT)
    # Facing +y, a point 0.3 rad to the left lies toward -x: the brick's centre is half a brick
    # beyond its lower edge.
    reach = distance + config.object_half_depth
    x, y = 0.5 - reach * math.sin(angle), 0.2 + reach * math.cos(angle)
    assert memory.sighted("red", x, y) == 1.0
    field = memory.sightings["red"]
    assert np.count_nonzero(field) == 1
    assert memory.sighted("green", x, y) == 0.0


def test_a_sighting_fades_where_the_camera_looks_again_and_does_not_see_it():
    memory = SceneMemory(MotionConfig())
    memory.seen_range = 0.9  # a camera tilted up: vision reported floor this far
    half = MotionConfig().object_half_depth
    seen = Detections(
        header=UNSTAMPED,
        image_stamp=0,
        detections=[Detection(color="red", kind="object", visible=True, angle=0.0, distance=0.3)],
    )
    memory.look(Pose(), seen, DT)
    for _ in range(30):  # a brick between the fingers hides the view: no evidence
        memory.look(Pose(), NOTHING, DT, occluded=True)
    assert memory.sighted("red", 0.3 + half, 0.0) == 1.0
    for _ in range(30):
        memory.look(Pose(), NOTHING, DT)
    assert memory.sighted("red", 0.3 + half, 0.0) < 0.01
    memory.look(
        Pose(),
        Detections(
            header=UNSTAMPED,
            image_stamp=0,
            detections=[
                Detection(color="red", kind="object", visible=True, angle=0.0, distance=0.75)
            ],
        ),
        DT,
    )
    for _ in range(30):  # near the footprint's far edge not seeing it is no evidence
        memory.look(Pose(), NOTHING, DT)
    assert memory.sighted("red", 0.75 + half, 0.0) == 1.0


def test_unexplored_floor_attracts_the_search_and_a_sighting_more():
    memory = SceneMemory(MotionConfig())
    memory.looked[memory._cx > -0.3] = 1.0  # everything looked at but the floor to the west
    pull = memory.attraction(Pose(0.0, 0.0, 1.0), "green")
    assert pull is not None and not pull.sighting
    assert abs(math.remainder(pull.direction - math.pi, 2 * math.pi)) < 0.2
    assert 0.5 < pull.strength <= 1.0
    memory.looked[:] = 1.0
    assert memory.attraction(Pose(), "green") is None  # nothing left to look at
    memory.sightings["green"] = np.zeros_like(memory.looked)
    memory.sightings["green"][memory.cell_of(0.0, 0.6)] = 1.0  # seen to the north before
    memory.looked[memory._cx > -0.3] = 0.0  # more unexplored floor to the east: still north
    pull = memory.attraction(Pose(), "green")
    assert pull is not None and pull.sighting
    assert abs(math.remainder(pull.direction - math.pi / 2, 2 * math.pi)) < 0.1
    assert abs(pull.distance - 0.6) < memory.cell
    red = memory.attraction(Pose(), "red")  # another colour's sighting does not pull
    assert (
        red is not None
        and not red.sighting
        and abs(math.remainder(red.direction, 2 * math.pi)) < 0.3
    )


def test_the_search_wanders_toward_the_floor_not_yet_looked_at():
    core = MotionCore()
    core.memory.looked[core.memory._cx > -0.4] = 1.0  # only the floor to the west is unexplored
    ex = _until_wander(core, 400)  # a full turn on the spot (about 5 s), then the wander starts
    assert ex is not None and ex.wander_left > 0 and ex.led
    assert abs(math.remainder(ex.heading - math.pi, 2 * math.pi)) < 0.3
    for _ in range(200):
        core.step(dt=DT, behaviors=_search(), detections=NOTHING)
    assert core.pose.x < -0.1  # it drove west


def test_without_the_memory_the_wander_keeps_its_fixed_angles():
    core = MotionCore(MotionConfig(memory=False))
    core.memory.looked[core.memory._cx > -0.4] = 1.0
    ex = _until_wander(core, 400)
    assert ex is not None and not ex.led
    assert abs(math.remainder(ex.heading - core.pose.theta, 2 * math.pi)) < 0.3  # straight on


def test_a_new_goal_resets_the_memory_and_a_regeneration_does_not():
    core = MotionCore()
    for _ in range(10):
        core.step(dt=DT, behaviors=_search("green"), detections=NOTHING)
    assert core.memory.looked.max() > 0.5
    # A regeneration: the colours are forgotten, then the same one is determined again.
    core.step(dt=DT, behaviors=Behaviors(header=UNSTAMPED, step=11, active=[]), detections=NOTHING)
    core.step(dt=DT, behaviors=_search("green", 12), detections=NOTHING)
    assert core.memory.resets == 0 and core.memory.looked.max() > 0.5
    core.step(dt=DT, behaviors=_search("red", 13))  # a new goal with another target
    assert core.memory.resets == 1 and core.memory.looked.max() == 0.0


def test_the_published_view_is_published_at_its_rate_and_fits_its_budget():
    config = MotionConfig()
    core = MotionCore(config)
    views = []
    for _ in range(round(5.0 / DT)):
        out = core.step(dt=DT, behaviors=_search(), detections=NOTHING)
        if out.memory is not None:
            views.append(out.memory)
    assert len(views) == 10  # 2 Hz over 5 s
    last = views[-1]
    assert last.searching == "green" and last.cols * last.rows == len(last.looked) > 0
    assert max(last.looked) >= 95  # the floor in view, looked at
    # The worst case: every cell looked at and the most sightings shown.
    memory = SceneMemory(config)
    memory.looked[:] = 1.0
    memory.sightings = {c: np.full_like(memory.looked, 0.5) for c in ("red", "green", "blue")}
    state = memory.state(Pose(), None, None)
    payload = encode(state)
    assert len(payload) < topic("motion/memory").max_bytes
    assert msgspec.json.decode(payload, type=SceneMemoryState) == state


def test_the_console_passes_the_memory_to_the_page_as_its_own_channel():
    from nad.services.console.core import ConsoleCore, Cursor

    core, cursor = ConsoleCore({"n": 0, "sha256": "", "path": "x"}), Cursor()
    core.frame(cursor)
    memory = MotionCore()
    for _ in range(10):
        out = memory.step(dt=DT, behaviors=_search(), detections=NOTHING)
        if out.memory is not None:
            state = out.memory
    core.on_memory(state)
    shown = core.frame(cursor)["memory"]
    assert shown["cols"] * shown["rows"] == len(shown["looked"]) == len(state.looked)
    assert shown["searching"] == "green" and shown["robot"]["theta"] == round(state.theta, 4)
    assert core.frame(cursor) is None or "memory" not in core.frame(cursor)  # sent once


def test_nad_plot_draws_the_memory_at_the_end_or_at_a_time(tmp_path):
    import cv2

    from nad.tools.commands import recording_plots as rp

    core, states = MotionCore(), []
    seen = Detections(
        header=UNSTAMPED,
        image_stamp=0,
        detections=[Detection(color="red", kind="object", visible=True, angle=0.2, distance=0.2)],
    )
    for k in range(round(3.0 / DT)):
        out = core.step(dt=DT, behaviors=_search(), detections=seen if k < 5 else NOTHING)
        if out.memory is not None:
            states.append(
                msgspec.structs.replace(
                    out.memory,
                    header=msgspec.structs.replace(out.memory.header, stamp=round(core.time * 1e9)),
                )
            )
    assert rp.memory_at(states, 0, None) is states[-1]
    assert rp.memory_at(states, 0, 1.2) is states[2]  # published at 0.045, 0.54, 1.04, 1.53 s ...
    assert rp.memory_at([], 0, None) is None
    path = rp.memory_figure(states[-1], tmp_path / "scene_memory.png", "Scene memory", 3.0)
    image = cv2.imread(str(path))
    assert image is not None and image.shape[0] > 200 and image.std() > 10


def test_a_turn_ends_early_where_the_floor_around_was_looked_at_and_not_elsewhere():
    # All looked at around the start: the turn on the spot is cut short and the wander leaves
    # for the unexplored floor to the west (memory-led, at the memory's speed).
    core = MotionCore()
    core.memory.seen_range = 0.9
    core.memory.looked[core.memory._cx > -1.0] = 1.0
    assert core.memory.unexplored_around(Pose()) <= core.config.memory_turn_done
    ex = _until_wander(core, 40)
    assert ex is not None and ex.wander_left > 0 and ex.led and ex.turned < math.pi / 2
    assert ex.wander_left >= core.config.memory_travel
    # Nothing looked at around: the same search turns the full circle first.
    fresh = MotionCore()
    fresh.memory.seen_range = 0.9
    assert fresh.memory.unexplored_around(Pose()) == 1.0
    for _ in range(40):
        fresh.step(dt=DT, behaviors=_search(), detections=NOTHING)
    ex = fresh._explore_attractor["target"]
    assert ex.wander_left <= 0 and ex.turned > 0.5


def _pushing_search(core: MotionCore, prox, ticks: int) -> list[tuple[float, float]]:
    from tests.motion.kinematic_world import behaviors, gripper

    active = behaviors("searchGround", "exploreGround", target="red", ground="lightblue")
    grip = gripper(arm=1.0, opening=1.0, present=True)
    return [
        core.step(dt=DT, behaviors=active, proximity=prox, gripper=grip).wheels
        for _ in range(ticks)
    ]


def _until_wander(core: MotionCore, ticks: int):
    """Search with nothing in view for up to ``ticks`` ticks: the target's exploration once its
    wander has started (or as it stands then, None if none began)."""
    ex = None
    for _ in range(ticks):
        core.step(dt=DT, behaviors=_search(), detections=NOTHING)
        ex = core._explore_attractor.get("target")
        if ex is not None and ex.wander_left > 0:
            break
    return ex


def prox(**readings: int) -> Proximity:
    """A reading of every IR sensor: the far background (30) but for the ones named (s0..s7)."""
    from tests.motion.kinematic_world import HEADER, SENSOR_ANGLES

    return Proximity(
        header=HEADER,
        values=[readings.get(f"s{i}", 30) for i in range(len(SENSOR_ANGLES))],
        angles=SENSOR_ANGLES,
    )


def test_a_pushing_wander_wedged_against_a_wall_backs_off_and_looks_elsewhere():

    def wandering_core() -> MotionCore:
        core = MotionCore()
        core.memory.seen_range = 0.9
        core.memory.looked[core.memory._cx < 1.0] = 1.0  # only the floor far east is unexplored
        return core

    # The brick in front of the -10 deg sensor; the 45 deg sensors see a wall ~80 mm off, the
    # same reading all along: odometry (dead reckoning here) says the robot drives, the IR that
    # it does not move.
    wedged, free = wandering_core(), wandering_core()
    backed = False
    for _ in range(1500):  # pushing, it wanders after memory_push_circles turns on the spot
        ((left, right),) = _pushing_search(wedged, prox(s1=100, s3=800, s4=100), 1)
        if left < 0 and right < 0:
            backed = True  # it backs off ...
            break
    assert backed
    # ... and the unexplored floor it was heading for counts as looked at (it cannot get there)
    ahead = wedged.memory.cell_of(*wedged.pose.to_odometry(1.5, 0.0))
    assert ahead is not None and wedged.memory.looked[ahead] > 0.99
    # Pushing over open floor (only the brick in view of the IR) is no wedge: it drives on.
    wheels = []
    while not free._wandering() and len(wheels) < 1500:
        wheels += _pushing_search(free, prox(s3=800), 1)
    wheels += _pushing_search(free, prox(s3=800), 100)
    assert all(left >= 0 or right >= 0 for left, right in wheels)
    assert free._wandering() and free._explore_attractor["ground"].led


def test_a_memory_led_wander_held_from_turning_is_blocked_and_the_next_leaves_at_a_fixed_angle():
    from nad.bus_schemas import Odometry

    # Only the floor to the west is unexplored: the wander is led there (heading about pi).
    core = MotionCore()
    core.memory.looked[core.memory._cx > -0.4] = 1.0
    ex = _until_wander(core, 400)
    assert ex is not None and ex.wander_left > 0 and ex.led
    # The robot no longer turns or moves (odometry says so: held between a post and a wall):
    # turning toward the memory's heading gets nowhere, so after wander_blocked_time it is
    # blocked, not exempt for ever as a turn under way.
    p, facing = core.pose, ex.heading - math.pi / 2  # a quarter turn off the wander's heading
    held = Odometry(header=UNSTAMPED, left=0.0, right=0.0, x=p.x, y=p.y, theta=facing)
    ticks = 0
    while ex.wander_left > 0 and ticks < 200:
        core.step(dt=DT, behaviors=_search(), detections=NOTHING, odometry=held)
        ticks += 1
    assert ex.wander_left <= 0 and ex.escape
    assert ticks * DT <= core.config.wander_blocked_time + 0.5
    # The next wander leaves at a fixed angle (the memory would pull into the same trap) ...
    wanders = ex.wanders
    for _ in range(400):
        core.step(dt=DT, behaviors=_search(), detections=NOTHING)
        if ex.wanders > wanders:
            break
    assert ex.wanders == wanders + 1 and not ex.led and not ex.escape
    # ... and one after that is led by the memory again.
    for _ in range(1200):
        core.step(dt=DT, behaviors=_search(), detections=NOTHING)
        if ex.wanders > wanders + 1:
            break
    assert ex.wanders == wanders + 2 and ex.led


def test_a_wander_pinned_between_two_things_backs_out_and_one_along_a_wall_does_not():

    def wandering(readings: Proximity) -> tuple[MotionCore, list[tuple[float, float]]]:
        core = MotionCore()
        core.memory.looked[core.memory._cx > -0.4] = 1.0  # led west, as above
        wheels = []
        for _ in range(400):
            wheels.append(core.step(dt=DT, behaviors=_search(), proximity=readings).wheels)
            ex = core._explore_attractor.get("target")
            if ex is not None and ex.wander_left > 0:
                break
        assert core._wandering()
        for _ in range(100):  # 4.5 s: the pin window is 2 s
            wheels.append(core.step(dt=DT, behaviors=_search(), proximity=readings).wheels)
        return core, wheels

    # Something 1 cm off on both sides (90 and -90 deg), the same readings all along: pinned.
    pinned, wheels = wandering(prox(s0=800, s5=800))
    assert any(left < 0 and right < 0 for left, right in wheels)  # it backs out
    assert pinned._explore_attractor["target"].wanders >= 2  # the pinned wander ended early
    # A wall on the left only (driving along it): the wander goes on, never backing.
    along, wheels = wandering(prox(s0=800))
    assert all(left >= 0 or right >= 0 for left, right in wheels)
    assert along._explore_attractor["target"].wanders == 1


def test_the_pushed_brick_casts_no_shadow_on_the_floor_ahead():
    # The brick between the fingers reads 800 on the -10 deg sensor (1 cm): as an obstacle it
    # would mark the floor behind it looked at out to memory_radius, and a pushing turn would
    # sweep that cone round the circle. Masked, the floor 1 m ahead stays unexplored.
    def looked_ahead(mask: bool) -> float:
        core = MotionCore(MotionConfig(shadow_mask_brick=mask))
        _pushing_search(core, prox(s3=800), 3)
        cell = core.memory.cell_of(1.0 * math.cos(-0.17), 1.0 * math.sin(-0.17))
        assert cell is not None
        return float(core.memory.looked[cell])

    assert looked_ahead(mask=True) == 0.0
    assert looked_ahead(mask=False) == 1.0
