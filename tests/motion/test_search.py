"""The search's choice of where to go next (services/motion/search.py) and its use by the core."""

from __future__ import annotations

import math

import numpy as np

from nad.services.motion.config import MotionConfig
from nad.services.motion.core import MotionCore
from nad.services.motion.scene_memory import SceneMemory
from nad.services.motion.search import choose_region, outside_hull, sector_of
from nad.services.motion.tracking import Pose
from tests.motion.test_scene_memory import DT, _pushing_search, _until_wander, prox

REGION = MotionConfig(search_choice="region")


def _polar(bearings: list[float], distance: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    return np.array(bearings), np.full(len(bearings), distance)


def _off(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


def test_sectors_are_centred_straight_ahead_and_wrap_round():
    idx = sector_of(np.array([0.0, 0.2, -0.2, math.pi / 2, math.pi, -math.pi, -math.pi / 2]), 12)
    assert idx.tolist() == [0, 0, 0, 3, 6, 6, 9]


def test_two_equal_regions_on_opposite_sides_do_not_average_into_the_middle():
    # Unexplored floor to the left and to the right, none ahead: a resultant would point straight
    # ahead (or nowhere); the choice goes to one of the two regions.
    bearing, dist = _polar([1.5, 1.6, 1.7, -1.5, -1.6, -1.7])
    region = choose_region(np.ones(6), bearing, dist, 12, 3.0)
    assert region is not None
    assert _off(region.bearing, 1.6) < 0.1 or _off(region.bearing, -1.6) < 0.1
    assert abs(region.distance - 0.5) < 1e-9
    assert abs(region.share - 0.5) < 1e-9


def test_more_floor_wins_unless_the_turn_to_it_costs_more():
    # A small region ahead, one three times larger behind.
    bearing = np.array([0.0] * 2 + [math.pi] * 6)
    dist = np.full(8, 0.5)
    patient = choose_region(np.ones(8), bearing, dist, 12, 3.0)  # exp(-pi/3) * 6 > 2
    assert patient is not None and _off(patient.bearing, math.pi) < 1e-6
    hurried = choose_region(np.ones(8), bearing, dist, 12, 0.5)  # exp(-2 pi) * 6 < 2
    assert hurried is not None and abs(hurried.bearing) < 1e-6


def test_the_distance_is_the_chosen_sectors_and_nothing_weighs_nothing():
    bearing = np.array([0.1, 0.1, 2.0])
    dist = np.array([0.4, 0.8, 0.3])
    region = choose_region(np.array([1.0, 1.0, 0.5]), bearing, dist, 12, 3.0)
    assert region is not None and abs(region.distance - 0.6) < 1e-9
    assert choose_region(np.zeros(3), bearing, dist, 12, 3.0) is None


def test_the_memory_goes_to_one_unexplored_region_where_the_resultant_went_between_two():
    # Everything looked at but two patches of floor, north-west and south-west of the robot
    # (facing east): the resultant points west, onto floor already seen; the region choice at
    # one of the two patches.
    def memory(choice: str) -> SceneMemory:
        m = SceneMemory(MotionConfig(search_choice=choice))  # type: ignore[arg-type]
        m.looked[:] = 1.0
        for sy in (1.0, -1.0):
            box = (np.abs(m._cx + 0.6) < 0.2) & (np.abs(m._cy - sy * 0.6) < 0.2)
            m.looked[box] = 0.0
        return m

    old = memory("resultant").attraction(Pose(), None)
    assert old is not None and _off(old.direction, math.pi) < 0.1
    new = memory("region").attraction(Pose(), None)
    assert new is not None and not new.sighting
    assert min(_off(new.direction, a) for a in (2.36, -2.36)) < 0.25
    assert abs(new.distance - 0.85) < 0.15


def test_a_sighting_beyond_view_range_is_gone_to_at_once_a_near_one_after_a_turn():
    def search(distance: float):
        core = MotionCore(REGION)
        core.memory.sightings["green"] = np.zeros_like(core.memory.looked)
        core.memory.sightings["green"][core.memory.cell_of(0.0, distance)] = 1.0
        return _until_wander(core, 10)

    far = search(1.2)  # remembered to the north, beyond the footprint's far edge
    assert far is not None and far.wander_left > 0 and far.led
    assert _off(far.heading, math.pi / 2) < 0.1 and far.turned < 0.5
    near = search(0.2)  # within view: not seen from here now, maybe stale: turn first
    assert near is not None and near.wander_left <= 0


def test_a_pushing_search_wanders_to_unexplored_floor_after_one_full_turn():
    # The floor around looked at but for the west: pushing, the turn still goes the full circle
    # (the brick hides the view's middle: a patch passed close by may never have been in view),
    # then the wander leaves for the west, without a second circle.
    # no decay over the turn's 13 s
    core = MotionCore(MotionConfig(memory_tau=1e6, search_choice="region", memory_push_circles=1))
    core.memory.seen_range = 0.9
    core.memory.looked[core.memory._cx > -1.0] = 1.0
    ticks = 0
    while not core._wandering() and ticks < 1000:
        _pushing_search(core, prox(s3=800), 1)
        ticks += 1
    ex = core._explore_attractor["ground"]
    assert core._wandering() and ex.led
    assert math.cos(ex.heading) < -0.5  # westward (the side the turn costs least)
    # the sweep's full circle, s (at the pushing turn the robot really makes: heading.py)
    turn = 2 * math.pi / (0.8 * core.config.push_turn_rate * core._turns.gain)
    assert turn <= ticks * DT < 1.5 * turn


def test_outside_the_hull_is_measured_from_its_nearest_edge_and_no_hull_is_none():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]])
    beyond = outside_hull(square, np.array([0.5, 1.3, -0.2]), np.array([0.5, 0.5, 1.2]), 0.1)
    assert beyond is not None
    assert beyond[0] < 0 and abs(beyond[1] - 0.3) < 1e-9 and abs(beyond[2] - 0.2) < 1e-9
    line = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]])
    assert outside_hull(line, np.zeros(1), np.zeros(1), 0.1) is None  # all on a line
    assert outside_hull(square[:2], np.zeros(1), np.zeros(1), 0.1) is None
    assert outside_hull(square * 0.2, np.zeros(1), np.zeros(1), 0.1) is None  # 0.04 m^2


def test_unexplored_floor_inside_the_known_floor_outweighs_that_beyond_it():
    # The robot drove along a wall (x = 0.1 m, northward) and saw bricks to its west: the
    # arena lies west. Nothing is looked at but a strip along the way; unexplored floor east
    # (beyond the wall) and west alike. Facing north, the region choice goes west, not east.
    def memory(outside: float) -> SceneMemory:
        m = SceneMemory(MotionConfig(search_outside=outside, search_choice="region"))
        m.looked[np.abs(m._cx) < 0.3] = 1.0
        for y in np.arange(-0.6, 0.61, 0.05):
            m.floor[m.cell_of(0.0, y)] = True
        for x, y in ((-0.9, -0.4), (-1.0, 0.5)):
            m.floor[m.cell_of(x, y)] = True  # sightings of other bricks and patches
        return m

    west = memory(0.25).attraction(Pose(0.0, 0.0, math.pi / 2), None)
    assert west is not None and math.cos(west.direction) < -0.5
    # Without the hull's weighting both sides weigh the same; the choice is no longer west's.
    even = memory(1.0).attraction(Pose(0.0, 0.0, math.pi / 2), None)
    assert even is not None
    assert even.strength < west.strength


def _pushing_core_with_ground_at(x: float, y: float) -> MotionCore:
    core = MotionCore()
    core.memory.seen_range = 0.9
    _pushing_search(core, prox(s3=800), 1)  # takes the colours
    track = core.tracks["ground"]
    track.aim, track.last_fix = (x, y), core.time - 5.0  # seen while the target was searched
    return core


def test_a_pushing_search_drives_at_once_to_a_ground_remembered_beyond_view_range():
    core = _pushing_core_with_ground_at(1.5, 0.5)
    _pushing_search(core, prox(s3=800), 10)
    ex = core._explore_attractor["ground"]
    assert core._wandering() and ex.to_estimate and ex.turned == 0.0
    assert _off(ex.heading, math.atan2(0.5, 1.5)) < 0.05
    start = math.hypot(1.5, 0.5)
    _pushing_search(core, prox(s3=800), 400)  # 18 s at explore_speed, dead-reckoned
    rel = core.tracks["ground"].relative(core.pose)
    assert rel is not None and math.hypot(*rel) < start - 0.5
    # the drive ends with the estimate within half the view range (not seen: a stale estimate)
    for _ in range(1000):
        _pushing_search(core, prox(s3=800), 1)
        ex = core._explore_attractor.get("ground")  # (facing the estimate: no exploration)
        if ex is None or not ex.to_estimate:
            break
    rel = core.tracks["ground"].relative(core.pose)
    assert rel is not None and math.hypot(*rel) < 0.5
    assert core.tracks["ground"].recall_given_up < core.tracks["ground"].last_fix  # not given up


def test_a_drive_to_a_far_estimate_stopped_short_gives_the_estimate_up():
    core = _pushing_core_with_ground_at(1.5, 0.0)
    track = core.tracks["ground"]
    # something close in front of every front sensor: the IR caps the speed, the wander is blocked
    _pushing_search(core, prox(s1=1000, s2=1000, s3=1000, s4=1000), 60)
    assert track.recall_given_up == track.last_fix
    assert not core._explore_attractor["ground"].to_estimate
    near = _pushing_core_with_ground_at(0.5, 0.0)  # within view range: faced first, as before
    _pushing_search(near, prox(s3=800), 10)
    assert not near._wandering()


def test_without_push_go_far_a_far_estimate_is_faced_as_before():
    core = MotionCore(MotionConfig(push_go_far=False))
    core.memory.seen_range = 0.9
    _pushing_search(core, prox(s3=800), 1)
    core.tracks["ground"].aim, core.tracks["ground"].last_fix = (1.5, 0.5), core.time - 5.0
    _pushing_search(core, prox(s3=800), 10)
    assert not core._wandering()


def test_a_pushing_search_chooses_by_region_while_the_search_without_a_brick_keeps_the_resultant():
    # Unexplored floor in two equal regions, west and east, the rest looked at: the resultant
    # of both points nowhere (they cancel); the region choice goes to one of them.
    m = SceneMemory(MotionConfig())  # defaults: search_choice "resultant", push "region"
    m.seen_range = 0.9
    m.looked[:] = 1.0
    m.looked[(np.abs(m._cx) > 0.5) & (np.abs(m._cx) < 0.8) & (np.abs(m._cy) < 0.2)] = 0.0
    assert m.attraction(Pose(), None, pushing=False) is None
    pull = m.attraction(Pose(), None, pushing=True)
    assert pull is not None and abs(math.cos(pull.direction)) > 0.9
