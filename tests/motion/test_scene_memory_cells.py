"""The scene memory works only on the cells a field may hold anything in: the same fields, bit
for bit, as on the whole grid."""

from __future__ import annotations

import math

import numpy as np

from nad.bus_schemas import UNSTAMPED, Detection, Detections
from nad.services.motion.config import MotionConfig
from nad.services.motion.obstacles import Obstacle
from nad.services.motion.scene_memory import SceneMemory, _arc, off_by
from nad.services.motion.tracking import Pose

DT = 0.045


def _seen(angle: float, distance: float) -> Detections:
    return Detections(
        header=UNSTAMPED,
        image_stamp=0,
        detections=[
            Detection(color="red", kind="object", visible=True, angle=angle, distance=distance),
            Detection(color="lightblue", kind="ground", visible=True, angle=-angle, distance=0.5),
        ],
    )


def _drive(memory: SceneMemory, ticks: int) -> None:
    """A robot circling, looking, seeing two colours, touching walls now and then."""
    rng = np.random.default_rng(5)
    memory.seen_range = 0.8
    for k in range(ticks):
        pose = Pose(0.4 * math.cos(k / 40), 0.4 * math.sin(k / 40), k / 40 + math.pi / 2)
        memory.decay(DT)
        if k % 3 == 0:
            hits = [Obstacle(1, float(rng.uniform(-math.pi, math.pi)), 0.01)]
            memory.feel(pose, hits)
        if k % 70 == 0:
            memory.blocked(pose, 0.02)
        seen = _seen(float(rng.uniform(-0.4, 0.4)), float(rng.uniform(0.2, 0.7)))
        memory.look(
            pose,
            seen if k % 5 else Detections(header=UNSTAMPED, image_stamp=0, detections=[]),
            DT,
            occluded=k % 11 == 0,
        )


def test_the_fields_equal_those_worked_out_on_the_whole_grid():
    boxed, whole = SceneMemory(MotionConfig()), SceneMemory(MotionConfig())
    assert whole.looked is not None  # handed out: it decays and fades every cell from now on
    _drive(boxed, 400)
    _drive(whole, 400)
    assert not boxed._handed_out and whole._handed_out
    assert np.array_equal(boxed._looked, whole._looked) and boxed._looked.max() > 0.9
    assert set(boxed.sightings) == set(whole.sightings) == {"red", "lightblue"}
    for color, field in boxed.sightings.items():
        assert np.array_equal(field, whole.sightings[color]), color


def test_a_field_written_from_outside_decays_everywhere():
    memory = SceneMemory(MotionConfig(memory_tau=1.0))
    memory.look(Pose(), Detections(header=UNSTAMPED, image_stamp=0, detections=[]), DT)
    far = memory.cell_of(-2.5, -2.5)
    memory.looked[far] = 1.0  # far from anything the memory wrote itself
    memory.decay(0.5)
    assert memory.looked[far] == math.exp(-0.5)


def test_a_shadow_felt_again_from_the_same_pose_is_the_one_worked_out_afresh():
    pose = Pose(0.3, -0.2, 0.7)
    kept, fresh = SceneMemory(MotionConfig()), SceneMemory(MotionConfig())
    for memory in (kept, fresh):
        memory.feel(pose, [Obstacle(2, 0.4, 0.01), Obstacle(3, -1.2, 0.02)])
        memory.decay(DT)
    fresh._polars.clear()  # works the cones' distances and angles out again
    for memory in (kept, fresh):
        # the same sensors from the same pose, nearer now: the cones behind start nearer
        memory.feel(pose, [Obstacle(2, 0.4, 0.0), Obstacle(3, -1.2, 0.005)])
    assert len(kept._polars) == 2 and np.array_equal(kept._looked, fresh._looked)
    assert kept._looked.max() == 1.0


def test_the_published_view_and_the_reads_equal_those_of_grids_handed_out():
    """Sightings kept as cells and levels publish, pull and answer as the grids would."""
    cells, grids = SceneMemory(MotionConfig()), SceneMemory(MotionConfig())
    assert grids.sightings == {}  # handed out from the start: grids from now on
    _drive(cells, 300)
    _drive(grids, 300)
    pose = Pose(0.1, -0.2, 0.4)
    assert cells.state(pose, None, "red") == grids.state(pose, None, "red")
    assert cells.state(pose, None, "red").sightings  # something sighted is shown
    for color in ("red", "lightblue", "green"):
        assert cells.attraction(pose, color) == grids.attraction(pose, color)
        for level in (0.0, 0.1, 0.5):
            assert cells.sighting_at_least(color, level) == grids.sighting_at_least(color, level)
        assert cells.sighted(color, 0.3, 0.2) == grids.sighted(color, 0.3, 0.2)
    assert not cells._handed_out


def test_deferred_decays_read_at_any_time_give_the_levels_decayed_every_tick():
    """A sighting's decays are applied when it is read or faded: reading one colour now and then
    (its levels brought up to date, the other's still owing) and the owed factors settled every
    so often leave the levels each tick's decay gave, bit for bit."""
    read, unread, grids = (SceneMemory(MotionConfig()) for _ in range(3))
    assert grids.sightings == {}  # handed out: every cell decays every tick
    for ticks in (7, 50, 1, 300, 13):
        for memory in (read, unread, grids):
            _drive(memory, ticks)
        assert read.sighting_at_least("red", 0.0) and read.sighted("red", 0.3, 0.2) >= 0.0
        assert not read._handed_out and len(read._decays) < 256
    assert any(since > 0 for spots in unread._spots.values() for _, since in spots.values())
    for color, field in grids.sightings.items():
        assert np.array_equal(read.sightings[color], field), color
        assert np.array_equal(unread.sightings[color], field), color


def _marked_outside(marked: np.ndarray, around: tuple[slice, slice], win: tuple[slice, slice]):
    """The cells of ``marked`` (a mask of window ``around``) that lie outside window ``win``."""
    rows, cols = np.nonzero(marked)
    rows, cols = rows + around[0].start, cols + around[1].start
    inside = (
        (rows >= win[0].start)
        & (rows < win[0].stop)
        & (cols >= win[1].start)
        & (cols < win[1].stop)
    )
    return int(np.count_nonzero(~inside))


def test_the_footprint_and_shadow_windows_hold_every_cell_the_wider_window_marks():
    """The footprint's masks and a shadow's cone are worked out on their bounding boxes' cells
    (a cell to spare each side): on the wider square window around the pose they mark no cell
    outside those boxes, so the fields are the same."""
    memory, c = SceneMemory(MotionConfig()), MotionConfig()
    fp = memory.footprint
    rng = np.random.default_rng(751)
    marked = 0
    for _ in range(3000):
        x, y = rng.uniform(-2.8, 2.8, 2)
        pose = Pose(float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
        edge = float(rng.uniform(fp.near, 1.2))
        square = memory._window(pose, edge + memory.cell)
        rx, ry = memory._frame(pose, square)
        cone = (rx >= fp.near) & (np.abs(ry) <= (rx - fp.forward) * math.tan(fp.half_angle))
        under = cone & (rx <= edge)
        marked += int(np.count_nonzero(under))
        assert _marked_outside(under, square, memory._footprint_window(pose, edge)) == 0
        around = memory._window(pose, c.memory_radius)
        direction, clearance = float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0, 0.05))
        rx, ry = memory._frame(pose, around)
        dist, bearing = np.hypot(rx, ry), np.arctan2(ry, rx)
        off = np.abs((bearing - direction + math.pi) % (2 * math.pi) - math.pi)
        behind = (
            (off <= c.shadow_half_angle)
            & (dist >= c.robot_radius + clearance + c.memory_cell)
            & (dist <= c.memory_radius)
        )
        marked += int(np.count_nonzero(behind))
        assert _marked_outside(behind, around, memory._cone_window(pose, direction, around)) == 0
    assert marked > 100_000


def _off_mask(bearing: np.ndarray, direction: float, half: float) -> np.ndarray:
    """The cone test as numpy works it out on every bearing (the reference)."""
    return np.abs((bearing - direction + math.pi) % (2 * math.pi) - math.pi) <= half


def test_a_shadow_cone_s_bearing_ends_put_every_bearing_where_the_angle_off_puts_it():
    """_arc's two comparisons give the cone test's answer for every bearing: random ones, the
    doubles next to each end (where rounding decides) and the ends of arctan2's range."""
    rng = np.random.default_rng(752)
    sensors = [float(a) for a in MotionConfig().sensor_angles]
    directions = sensors + [0.0, math.pi, -math.pi, 0.15, -0.15, *rng.uniform(-4, 4, 300)]
    for direction in directions:
        for half in (0.15, float(rng.uniform(0.01, 1.5))):
            arc = _arc(direction, half)
            assert arc is not None
            start, end, wraps = arc
            near = [np.nextafter(x, t) for x in (start, end) for t in (-9.0, 9.0)]
            for _ in range(3):
                near = near + [np.nextafter(x, t) for x in near for t in (-9.0, 9.0)]
            bearing = np.concatenate(
                [rng.uniform(-math.pi, math.pi, 2000), near, [start, end, -math.pi, math.pi, 0.0]]
            )
            bearing = bearing[(bearing >= -math.pi) & (bearing <= math.pi)]
            inside = (
                (bearing >= start) | (bearing < end)
                if wraps
                else ((bearing >= start) & (bearing < end))
            )
            expected = _off_mask(bearing, direction, half)
            assert np.array_equal(inside, expected), (direction, half)
            assert off_by(start, direction) <= half and expected.any() and not expected.all()
            assert [off_by(float(b), direction) <= half for b in bearing[:50]] == list(
                expected[:50]
            )


def test_a_shadow_marks_the_cells_the_angle_off_puts_in_its_cone():
    """_polar's cone (by its bearing ends; a cone too wide for them by the angle off itself) is
    the cone of the angle off on whole windows."""
    rng = np.random.default_rng(753)
    for k in range(300):
        c = MotionConfig(shadow_half_angle=0.15 if k % 3 else 1.8)
        memory = SceneMemory(c)
        x, y = rng.uniform(-2.5, 2.5, 2)
        pose = Pose(float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
        direction = float(rng.choice([*MotionConfig().sensor_angles, 0.0, rng.uniform(-3, 3)]))
        win = memory._window(pose, c.memory_radius)
        rx, ry = memory._frame(pose, win)
        dist, within = memory._polar(pose, win, direction)
        assert np.array_equal(dist, np.hypot(rx, ry))
        expected = _off_mask(np.arctan2(ry, rx), direction, c.shadow_half_angle)
        assert np.array_equal(within, expected) and expected.any()
        assert (_arc(direction, c.shadow_half_angle) is None) == (k % 3 == 0)
