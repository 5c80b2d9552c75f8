"""Memory of the scene: an allocentric field over the floor, in the odometry frame (pure, no I/O).

Two kinds of field over square cells of ``memory_cell`` metres, centred on the odometry origin:

- the *looked* field L(x, t) in [0, 1]: where the camera's floor footprint F(x, t) has been,
      dL/dt = -L / memory_tau + F (1 - L) / look_tau
  (a leaky integrator: under the footprint it rises to 1 within look_tau, elsewhere it decays
  with memory_tau, so an old belief, drifted with the odometry, fades);
- one *sighting* field S_c(x, t) in [0, 1] per colour, set to 1 at the floor cell where vision
  saw colour c (angle + distance through the odometry pose), cleared under the footprint where
  c is not seen any more, and decaying like L:
      dS_c/dt = -S_c / memory_tau - F (1 - D_c) S_c / look_tau,   S_c = 1 where D_c (seen).

Exploration reads them as a heading attractor (``attraction``): the resultant direction of the
floor around the robot, each cell weighted by how unexplored it is and how near, plus the
remembered sightings of the searched colour. A remembered sighting only attracts: success still
needs the real detection. The camera geometry comes from vision's pinhole model and the robot's
camera (bus_schemas.robot); the footprint reaches no further than the farthest floor distance
vision has reported (a camera tilted up sees further than the default one) and ``look_range``.
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from nad.bus_schemas import UNSTAMPED, Detections, robot
from nad.bus_schemas.scene_memory import SceneMemoryState, Sighting
from nad.services.motion.config import MotionConfig
from nad.services.motion.obstacles import SEEN_SENSOR, Obstacle
from nad.services.motion.search import choose_region, outside_hull
from nad.services.motion.tracking import Pose
from nad.services.vision.geometry import default_camera_model, floor_point, pixel_azimuth

_outer = np.multiply.outer
_SHOWN = 0.02  # cells below this level are left out of the published grid
_MAX_OWED = 256  # decay factors a sighting's level may owe before all are brought up to date
Box = tuple[int, int, int, int]  # rows row0..row1, columns col0..col1 (ends excluded)
_SIGN = 1 << 63  # a double's sign bit (see _ordinal)
Angles = TypeVar("Angles", float, np.ndarray)


def off_by(bearing: Angles, direction: float) -> Angles:
    """The angle (rad, 0..pi) of ``bearing`` (or of each) off ``direction``, as a shadow's
    cone takes it."""
    return abs((bearing - direction + math.pi) % (2 * math.pi) - math.pi)


def _ordinal(x: float) -> int:
    """``x``'s place among the doubles: consecutive doubles, consecutive integers."""
    bits = struct.unpack("<Q", struct.pack("<d", x))[0]
    return -(bits & (_SIGN - 1)) if bits & _SIGN else bits


def _double(place: int) -> float:
    """The double at ``place`` (see _ordinal)."""
    return struct.unpack("<d", struct.pack("<Q", (-place) | _SIGN if place < 0 else place))[0]


@functools.lru_cache(maxsize=64)  # per sensor direction: a handful
def _arc(direction: float, half: float) -> tuple[float, float, bool] | None:
    """The bearings b (doubles in [-pi, pi], arc tangents') with ``off_by(b, direction) <=
    half``, as (start, end, wraps): start <= b < end, or (wraps) b < end or b >= start. Each
    step of off_by rounds monotonically on either side of ``direction`` (its wrap lies opposite,
    far outside the cone), so the answer flips only near direction -+ half; each flip is found
    among the doubles there by bisection: a bearing is in exactly when off_by says so. None:
    a cone these two ends do not describe."""

    def inside(b: float) -> bool:
        return off_by(b, direction) <= half

    if not 1e-6 < half < math.pi / 2:
        return None
    pi, flips = math.pi, set()
    for edge in (direction - half, direction + half, -pi, pi):
        x = (edge + pi) % (2 * pi) - pi  # into [-pi, pi); off_by's rounding is far below 1e-9
        a, b = max(-pi, x - 1e-9), min(pi, x + 1e-9)
        if inside(a) == inside(b):
            continue
        below, above = _ordinal(a), _ordinal(b)  # inside(below) != inside(above)
        while above - below > 1:
            mid = (below + above) // 2
            below, above = (below, mid) if inside(_double(mid)) == inside(b) else (mid, above)
        flips.add((_double(above), inside(b)))
    ordered = sorted(flips)
    if [on for _, on in ordered] == [True, False] and not inside(-pi):
        return ordered[0][0], ordered[1][0], False
    if [on for _, on in ordered] == [False, True] and inside(-pi):
        return ordered[1][0], ordered[0][0], True
    return None


def _grown(box: Box | None, win: tuple[slice, slice]) -> Box:
    """``box`` grown to hold the cells of window ``win``."""
    r0, r1, c0, c1 = win[0].start, win[0].stop, win[1].start, win[1].stop
    if box is None:
        return r0, r1, c0, c1
    # min and max spelt out: the builtins parse their arguments, ten times a comparison's cost
    b0, b1, b2, b3 = box
    return (
        r0 if r0 < b0 else b0,
        r1 if r1 > b1 else b1,
        c0 if c0 < b2 else b2,
        c1 if c1 > b3 else b3,
    )


@dataclass(frozen=True)
class Footprint:
    """The camera's view of the floor, robot frame: from ``near`` to ``far`` ahead of the robot's
    centre, within ``half_angle`` of the heading as seen from the camera at ``forward``."""

    near: float
    far: float
    half_angle: float
    forward: float


def camera_footprint() -> Footprint:
    """The default camera's floor footprint (bus_schemas.robot), from vision's geometry."""
    cols, rows = robot.CAMERA_WIDTH, robot.CAMERA_HEIGHT_PX
    camera = default_camera_model(cols, rows)
    bottom = floor_point(cols / 2, rows - 0.5, rows - 0.5, camera, rows, cols)
    top = floor_point(cols / 2, -0.5, -0.5, camera, rows, cols)
    near = bottom[0] if bottom is not None else camera.forward
    far = top[0] if top is not None else math.inf
    half = abs(pixel_azimuth(-0.5, rows / 2, camera, rows, cols))
    return Footprint(near, far, half, camera.forward)


@dataclass
class _Footprint:
    """The camera's floor footprint at one pose, as cells of the grid (see _look_masks)."""

    win: tuple[slice, slice]  # the window that holds it
    inside: np.ndarray  # 1.0 under the footprint, 0.0 elsewhere in the window
    rx: np.ndarray  # the window's cells' forward distance, robot frame
    cone: np.ndarray  # ahead of its near edge, within its half angle
    edge: float  # its far edge, m ahead
    sure: np.ndarray | None = None  # see _sure


@dataclass(frozen=True)
class Attraction:
    """The memory's pull on the search's heading."""

    direction: float  # rad, odometry frame
    strength: float  # 0..1: the resultant's share of the total weight
    distance: float  # m, weighted mean distance of what pulls
    sighting: bool  # a remembered sighting of the searched colour pulls (not unexplored floor)


class SceneMemory:
    """The looked and sighting fields; call :meth:`decay` every tick and :meth:`look` per frame."""

    def __init__(self, config: MotionConfig, footprint: Footprint | None = None) -> None:
        self.config = config
        self.footprint = footprint or camera_footprint()
        self.cell = config.memory_cell
        self.n = max(1, round(2 * config.memory_extent / self.cell))
        self.origin = -self.n * self.cell / 2  # odometry x (and y) of the grid's corner
        centres = self.origin + self.cell * (np.arange(self.n) + 0.5)
        self._centres = centres  # x of each column's centres, y of each row's
        self._cx, self._cy = np.meshgrid(centres, centres)  # [row = y, col = x]
        self._frames: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}  # see _robot_frame
        self._masks: tuple[tuple, _Footprint] | None = None  # see _look_masks
        self._polars: dict[tuple, tuple] = {}  # see _polar
        self.seen_range = self.footprint.far  # grows with the farthest detection vision reports
        self._looked = np.zeros((self.n, self.n))
        # The sighting fields: a colour's few cells above 0 and their levels ((row, col) ->
        # (level, since); plain floats take the same products as numpy's, at a fraction of the
        # cost of its calls on grids), until ``sightings`` hands grids out: then those
        # (_sightings). Decay is deferred: a level still owes the factors _decays[since:], which
        # are applied in turn when it is read or faded (see _levels), the same products.
        self._spots: dict[str, dict[tuple[int, int], tuple[float, int]]] = {}
        self._decays: list[float] = []
        self._sightings: dict[str, np.ndarray] = {}
        # The cells the looked field may hold anything but 0 in (row0, row1, col0, col1; None:
        # none): decay multiplies only those (0 * k is 0: the same field, bit for bit, at a
        # fraction of the cells). A field handed out (``looked``, ``sightings``) may be written
        # anywhere.
        self._looked_box: Box | None = None
        self._handed_out = False
        self.resets = 0
        # Cells known to be the arena's floor: where the robot has been, where it saw something.
        self.floor = np.zeros((self.n, self.n), dtype=bool)
        self._floor_cells: set[tuple[int, int]] = set()  # floor's True cells (a write costs more)
        self._hull: tuple[int, np.ndarray | None] = (-1, None)  # (floor cells, outside_hull)

    @property
    def looked(self) -> np.ndarray:
        """The looked field [row = y, col = x] (a caller may write it: decay then takes it all)."""
        self._handed_out = True
        return self._looked

    @property
    def sightings(self) -> dict[str, np.ndarray]:
        """The sighting field of each colour seen (a caller may write them, as ``looked``)."""
        if not self._handed_out:
            self._sightings = {color: self._grid(self._levels(color)) for color in self._spots}
            self._spots, self._decays = {}, []
        self._handed_out = True
        return self._sightings

    @sightings.setter
    def sightings(self, fields: dict[str, np.ndarray]) -> None:
        self._handed_out, self._spots, self._decays = True, {}, []
        self._sightings = fields

    def _grid(self, levels: dict[tuple[int, int], float]) -> np.ndarray:
        """A colour's sighting cells as a grid (0 elsewhere)."""
        field = np.zeros((self.n, self.n))
        if levels:
            rows, cols = zip(*levels, strict=True)
            field[rows, cols] = list(levels.values())
        return field

    def _levels(self, color: str) -> dict[tuple[int, int], float]:
        """``color``'s sighting cells and their levels now (brought up to date in place)."""
        spots, decays = self._spots.get(color, {}), self._decays
        now = len(decays)
        for cell, (level, since) in spots.items():
            if since < now:
                # math.prod multiplies in turn from ``start``: decay's products, bit for bit
                spots[cell] = (math.prod(decays[since:], start=level), now)
        return {cell: level for cell, (level, _) in spots.items()}

    def _settle_decays(self) -> None:
        """Every level brought up to date and the owed factors dropped (their list stays short)."""
        for color in self._spots:
            self._levels(color)
        self._decays.clear()
        for spots in self._spots.values():
            for cell, (level, _) in spots.items():
                spots[cell] = (level, 0)

    def _field(self, color: str | None) -> np.ndarray | None:
        """``color``'s sighting field as a grid (None: never sighted)."""
        if color is None:
            return None
        if self._handed_out:
            return self._sightings.get(color)
        return self._grid(self._levels(color)) if color in self._spots else None

    def reset(self) -> None:
        """Forget everything (a new goal)."""
        self._looked[:] = 0.0
        self._sightings.clear()
        self._spots.clear()
        self._decays.clear()
        self._looked_box = None
        self.floor[:] = False
        self._floor_cells.clear()
        self.resets += 1

    def decay(self, dt: float) -> None:
        if dt <= 0:
            return
        k = math.exp(-dt / self.config.memory_tau)
        if self._handed_out:
            self._looked *= k
            for field in self._sightings.values():
                field *= k
            return
        # whole rows: a block of full rows is contiguous, which numpy multiplies many times as
        # fast per cell as a strided box (the whole 120 x 120 grid took less than a 45 x 45 box)
        if self._looked_box is not None:
            self._looked[self._looked_box[0] : self._looked_box[1]] *= k
        if self._spots:  # (before the first sighting, nothing owes a decay)
            self._decays.append(k)
            if len(self._decays) >= _MAX_OWED:
                self._settle_decays()

    def _window_of(
        self, points: list[tuple[float, float]], within: tuple[slice, slice]
    ) -> tuple[slice, slice]:
        """The part of window ``within`` whose cells' centres may lie in the bounding box of
        ``points`` (odometry frame), a cell to spare on each side."""
        return self._bounded([x for x, _ in points], [y for _, y in points], within)

    def _bounded(
        self, xs: list[float], ys: list[float], within: tuple[slice, slice]
    ) -> tuple[slice, slice]:
        """:meth:`_window_of` the points (xs[i], ys[i])."""
        cols, rows, origin, cell = within[1], within[0], self.origin, self.cell
        # the cells holding the box's ends (a centre inside lies in one of those or between),
        # and one more on each side for rounding
        c0 = math.floor((min(xs) - origin) / cell) - 1
        c1 = math.ceil((max(xs) - origin) / cell) + 1
        r0 = math.floor((min(ys) - origin) / cell) - 1
        r1 = math.ceil((max(ys) - origin) / cell) + 1
        # max(cols.start, c0) and the like, spelt out (see _grown)
        c0 = c0 if c0 > cols.start else cols.start
        c1 = c1 if c1 < cols.stop else cols.stop
        r0 = r0 if r0 > rows.start else rows.start
        r1 = r1 if r1 < rows.stop else rows.stop
        return slice(r0, r1 if r1 > r0 else r0), slice(c0, c1 if c1 > c0 else c0)

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        """(row, col) of the cell holding odometry point (x, y), None outside the grid."""
        col, row = (
            math.floor((x - self.origin) / self.cell),
            math.floor((y - self.origin) / self.cell),
        )
        return (row, col) if 0 <= row < self.n and 0 <= col < self.n else None

    def _window(self, pose: Pose, radius: float) -> tuple[slice, slice]:
        origin, cell, n = self.origin, self.cell, self.n
        lo_c = math.floor((pose.x - radius - origin) / cell)
        hi_c = math.ceil((pose.x + radius - origin) / cell) + 1
        lo_r = math.floor((pose.y - radius - origin) / cell)
        hi_r = math.ceil((pose.y + radius - origin) / cell) + 1
        # max(0, lo_c) and the like, spelt out (see _grown)
        lo_c, hi_c = (lo_c if lo_c > 0 else 0), (hi_c if hi_c < n else n)
        lo_r, hi_r = (lo_r if lo_r > 0 else 0), (hi_r if hi_r < n else n)
        return slice(lo_r, hi_r if hi_r > lo_r else lo_r), slice(
            lo_c, hi_c if hi_c > lo_c else lo_c
        )

    def _robot_frame(self, pose: Pose, win: tuple[slice, slice]) -> tuple[np.ndarray, np.ndarray]:
        """The window's cell centres in the robot frame (read-only: the same pose and window,
        asked for several times a tick and in every tick the robot stands still, are kept)."""
        key = (pose.x, pose.y, pose.theta, win[0].start, win[0].stop, win[1].start, win[1].stop)
        kept = self._frames.get(key)
        if kept is not None:
            return kept
        rx, ry = self._frame(pose, win)
        rx.flags.writeable = ry.flags.writeable = False
        if len(self._frames) >= 8:
            self._frames.clear()
        self._frames[key] = rx, ry
        return rx, ry

    def _frame(self, pose: Pose, win: tuple[slice, slice]) -> tuple[np.ndarray, np.ndarray]:
        """The window's cell centres in the robot frame, worked out (not kept)."""
        # A cell's dx depends on its column only, dy on its row: worked out once per column and
        # row, the products broadcast (each cell's values the same operations as on 2-D grids).
        dx = self._centres[win[1]] - pose.x
        dy = self._centres[win[0]] - pose.y
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        # rx = c dx + s dy and ry = -s dx + c dy in one sum: [c dx, -s dx] + [s dy, c dy]
        both = _outer((c, -s), dx)[:, None, :] + _outer((s, c), dy)[:, :, None]
        return both[0], both[1]

    def far_edge(self) -> float:
        look, seen = self.config.look_range, self.seen_range
        return seen if seen < look else look  # min(look, seen), spelt out (see _grown)

    def _footprint_window(self, pose: Pose, edge: float) -> tuple[slice, slice]:
        """The cells of the square window around ``pose`` (the footprint's far edge and a cell
        each way) that may lie under the footprint: those within its bounding box."""
        fp = self.footprint
        win = self._window(pose, edge + self.cell)
        far = max(fp.near, edge)
        half = max(0.0, (far - fp.forward) * math.tan(fp.half_angle))
        # the corners' odometry points as Pose.to_odometry gives them, its cos and sin once
        # (near and far edge, each at -half and half across)
        c, s, x, y, near = math.cos(pose.theta), math.sin(pose.theta), pose.x, pose.y, fp.near
        xs = [
            x + c * near - s * -half,
            x + c * near - s * half,
            x + c * far - s * -half,
            x + c * far - s * half,
        ]
        ys = [
            y + s * near + c * -half,
            y + s * near + c * half,
            y + s * far + c * -half,
            y + s * far + c * half,
        ]
        return self._bounded(xs, ys, win)

    def look(self, pose: Pose, detections: Detections, dt: float, occluded: bool = False) -> None:
        """One camera frame: the footprint is looked at; each visible colour is sighted where its
        region's lower edge meets the floor, and cleared where it was but is not seen now (not
        while ``occluded``: a brick between the fingers hides much of the view)."""
        c = self.config
        for d in detections.detections:
            # max(seen_range, distance), spelt out (see _grown)
            usable = d.visible and math.isfinite(d.distance) and not d.at_bottom
            if usable and d.distance > self.seen_range:
                self.seen_range = d.distance
        here = self.cell_of(pose.x, pose.y)
        if here is not None:
            self._on_floor(here)
        masks = self._look_masks(pose)
        win = masks.win
        rise = 1.0 - math.exp(-(0.0 if dt < 0.0 else dt) / c.look_tau)
        # before + (1 - before) rise under the footprint; elsewhere + 0.0, the same value: the
        # same bits as a masked gather and scatter, which cost numpy many times a product.
        view = self._looked[win]
        gain = 1.0 - view  # then in place: one array made, not three
        gain *= rise
        gain *= masks.inside
        view += gain
        self._looked_box = _grown(self._looked_box, win)
        seen: dict[str, tuple[int, int]] = {}
        for d in detections.detections:
            if not (d.visible and math.isfinite(d.angle) and math.isfinite(d.distance)):
                continue
            beyond = c.object_half_depth if d.kind == "object" else c.memory_patch_depth
            reach = d.distance + beyond
            spot = self.cell_of(
                *pose.to_odometry(reach * math.cos(d.angle), reach * math.sin(d.angle))
            )
            if spot is not None:
                seen[d.color] = spot
                self._on_floor(spot)
        # Not seen where it was: only well inside the footprint is that evidence (at its far edge
        # a patch's near edge may lie just beyond the image, a brick just above it).
        if self._handed_out:
            self._sight_grids(seen, win, self._sure(masks), None if occluded else 1.0 - rise)
            return
        for color in seen:
            self._spots.setdefault(color, {})
        decays = self._decays
        now = len(decays)
        if not occluded:  # looked at, not seen there now: the sighting fades
            (rows, cols), k = win, 1.0 - rise
            r0, r1, c0, c1 = rows.start, rows.stop, cols.start, cols.stop
            for spots in self._spots.values():
                for row, col in spots:
                    if r0 <= row < r1 and c0 <= col < c1 and self._sure(masks)[row - r0, col - c0]:
                        level, since = spots[row, col]  # its decays owed first, in turn
                        spots[row, col] = (math.prod(decays[since:], start=level) * k, now)
        for color, cell in seen.items():
            self._spots[color][cell] = (1.0, now)

    def _sight_grids(
        self,
        seen: dict[str, tuple[int, int]],
        win: tuple[slice, slice],
        sure: np.ndarray,
        k: float | None,
    ) -> None:
        """:meth:`look`'s sightings on grids handed out: each faded by ``k`` under ``sure`` (a
        mask of window ``win``; None: not faded), set to 1 where ``seen``."""
        for color in sorted(set(self._sightings) | set(seen)):
            field = self._sightings.get(color)
            if field is None:  # (setdefault would make a grid of zeros every time)
                field = self._sightings[color] = np.zeros((self.n, self.n))
            if k is not None:  # looked at, not seen there now: the sighting fades
                field[win][sure] *= k
            if color in seen:
                field[seen[color]] = 1.0

    def _on_floor(self, cell: tuple[int, int]) -> None:
        if cell not in self._floor_cells:  # a set's look-up costs less than an array's write
            self._floor_cells.add(cell)
            self.floor[cell] = True

    def _look_masks(self, pose: Pose) -> _Footprint:
        """The cells under the camera's floor footprint at ``pose`` (its far edge as now), kept
        for the pose and edge (every tick the robot stands still asks again)."""
        edge = self.far_edge()
        key = (pose.x, pose.y, pose.theta, edge)
        if self._masks is not None and self._masks[0] == key:
            return self._masks[1]
        fp = self.footprint
        win = self._footprint_window(pose, edge)
        rx, ry = self._frame(pose, win)
        # ahead of the near edge, within the half angle as seen from the camera (in place where
        # an operand is not needed again: fewer arrays made)
        half_width = rx - fp.forward
        half_width *= math.tan(fp.half_angle)
        cone = np.abs(ry, out=ry) <= half_width
        cone &= rx >= fp.near
        # as 1.0 / 0.0: a bool array's cast costs numpy less than a product cast to float
        inside = (cone & (rx <= edge)).astype(float)
        masks = _Footprint(win, inside, rx, cone, edge)
        self._masks = (key, masks)
        return masks

    def _sure(self, masks: _Footprint) -> np.ndarray:
        """The footprint's cells at least ``memory_clear_margin`` inside its far edge (worked
        out when a sighting lies in the window, once per footprint)."""
        if masks.sure is None:
            masks.sure = masks.cone & (masks.rx <= masks.edge - self.config.memory_clear_margin)
        return masks.sure

    def feel(self, pose: Pose, hits: Sequence[Obstacle]) -> None:
        """IR sensors touching something (a wall, a post): the floor behind it, in a narrow cone
        out to ``memory_radius``, cannot be reached from here and counts as looked at."""
        c = self.config
        self._shadow(pose, [h for h in hits if h.clearance <= c.shadow_clearance])

    def blocked(self, pose: Pose, clearance: float) -> None:
        """Something ``clearance`` ahead of the body stopped a wander (a pushed brick pressed
        against a wall): the floor straight ahead, as behind a touched obstacle, counts as
        looked at, so the memory pulls elsewhere."""
        self._shadow(pose, [Obstacle(SEEN_SENSOR, 0.0, clearance)])

    def _shadow(self, pose: Pose, close: list[Obstacle]) -> None:
        c = self.config
        if not close:
            return
        around = self._window(pose, c.memory_radius)
        for h in close:
            # the cells of the window around that may lie in the cone behind the hit
            win = self._cone_window(pose, h.direction, around)
            dist, within = self._polar(pose, win, h.direction)
            behind = (
                within
                & (dist >= c.robot_radius + h.clearance + c.memory_cell)
                & (dist <= c.memory_radius)
            )
            np.putmask(self._looked[win], behind, 1.0)  # as [behind] = 1.0, a third cheaper
            self._looked_box = _grown(self._looked_box, win)

    def _polar(
        self, pose: Pose, win: tuple[slice, slice], direction: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The window's cells' distance from ``pose`` and whether they lie within
        ``shadow_half_angle`` of ``direction`` (robot frame, off_by), kept for the pose, window
        and direction: a robot pressed against a wall feels it again from the same pose in the
        next ticks (a sensor's direction does not change), and the arc tangents and hypotenuses
        are most of a shadow's work."""
        key = (pose.x, pose.y, pose.theta, direction, win[0].start, win[0].stop, win[1].start)
        kept = self._polars.get(key)
        if kept is not None and kept[0] == win:
            return kept[1]
        rx, ry = self._robot_frame(pose, win)
        dist, bearing = np.hypot(rx, ry), np.arctan2(ry, rx)
        half = self.config.shadow_half_angle
        arc = _arc(direction, half)
        if arc is None:
            within = off_by(bearing, direction) <= half
        elif arc[2]:  # the bearings off_by puts within half: two comparisons, not its steps
            within = (bearing >= arc[0]) | (bearing < arc[1])
        else:
            within = bearing >= arc[0]
            within &= bearing < arc[1]
        dist.flags.writeable = within.flags.writeable = False
        if len(self._polars) >= 8:
            self._polars.clear()
        self._polars[key] = (win, (dist, within))
        return dist, within

    def _cone_window(
        self, pose: Pose, direction: float, within: tuple[slice, slice]
    ) -> tuple[slice, slice]:
        """The part of ``within`` in the bounding box of the cone of ``shadow_half_angle``
        about ``direction`` (robot frame) out to ``memory_radius``: its apex, the ends of its
        arc and the arc's points that face along an axis."""
        c = self.config
        heading, half, radius = pose.theta + direction, c.shadow_half_angle, c.memory_radius
        angles = [heading - half, heading + half]
        for axis in (0.0, math.pi / 2, math.pi, -math.pi / 2):
            if abs((axis - heading + math.pi) % (2 * math.pi) - math.pi) <= half + 1e-9:
                angles.append(axis)
        points = [(pose.x, pose.y)]
        points += [(pose.x + radius * math.cos(a), pose.y + radius * math.sin(a)) for a in angles]
        return self._window_of(points, within)

    def unexplored_around(self, pose: Pose) -> float:
        """The share of the floor in view range around ``pose`` (a ring from the footprint's near
        to its far edge, every direction) not looked at: what a turn on the spot could still see."""
        far = self.far_edge()
        win = self._window(pose, far)
        rx, ry = self._robot_frame(pose, win)
        dist = np.hypot(rx, ry)
        ring = (dist >= self.footprint.near) & (dist <= far)
        count = int(np.count_nonzero(ring))
        return 1.0 if count == 0 else float((1.0 - self._looked[win][ring]).sum()) / count

    def sighting_at_least(self, color: str | None, level: float) -> bool:
        """Is any sighting of ``color`` (anywhere) at least ``level``?"""
        if self._handed_out or color is None:
            field = self._sightings.get(color) if color is not None else None
            return field is not None and float(field.max()) >= level
        if color not in self._spots:
            return False
        # a grid's maximum: the highest level, or its 0 cells' (levels are not negative)
        return max(self._levels(color).values(), default=0.0) >= level

    def sighted(self, color: str, x: float, y: float) -> float:
        cell = self.cell_of(x, y)
        if not self._handed_out:
            if color not in self._spots or cell is None:
                return 0.0
            return self._levels(color).get(cell, 0.0)
        field = self._sightings.get(color)
        return 0.0 if field is None or cell is None else float(field[cell])

    def attraction(self, pose: Pose, color: str | None, pushing: bool = False) -> Attraction | None:
        """The heading attractor of the search: toward the remembered sightings of ``color``
        around the robot if one is at least ``memory_sighting_level``, else toward the
        unexplored floor; None when nothing attracts (everything near has been looked at).
        ``search_choice`` "region": the sector of floor of the highest utility
        (search.choose_region; a turn costs more while ``pushing``); "resultant": the resultant
        of all the weight around."""
        c = self.config
        choice = c.push_search_choice if pushing else c.search_choice
        win = self._window(pose, c.memory_radius)
        rx, ry = self._robot_frame(pose, win)
        dist = np.hypot(rx, ry)
        near = (dist <= c.memory_radius) & (dist >= self.footprint.near)
        nearness = np.exp(-dist / c.memory_reach) * near
        weight = (1.0 - self._looked[win]) * nearness
        sighted = self._field(color)
        led = (
            sighted is not None
            and float((sighted[win] * near).max(initial=0.0)) >= c.memory_sighting_level
        )
        if led and sighted is not None:
            # A remembered sighting of what is searched comes first: only the sightings pull.
            weight = sighted[win] * nearness
        elif choice == "region":
            weight = weight * self._inside_weight(win)
        bearing = np.arctan2(ry, rx)
        if choice == "region":
            scale = c.search_push_turn_scale if pushing else c.search_turn_scale
            region = choose_region(weight, bearing, dist, c.search_sectors, scale)
            if region is None or region.share < c.memory_min_pull:
                return None
            return Attraction(pose.theta + region.bearing, region.share, region.distance, led)
        total = float(weight.sum())
        if total <= 1e-9:
            return None
        sx, cx = float((weight * np.sin(bearing)).sum()), float((weight * np.cos(bearing)).sum())
        strength = math.hypot(sx, cx) / total
        if strength < c.memory_min_pull:
            return None
        distance = float((weight * dist).sum()) / total
        return Attraction(pose.theta + math.atan2(sx, cx), strength, distance, led)

    def _inside_weight(self, win: tuple[slice, slice]) -> np.ndarray | float:
        """1 for cells within ``search_hull_margin`` of the convex hull of the floor known to be
        the arena's (search.outside_hull), ``search_outside`` beyond; 1 while there is no hull."""
        c = self.config
        count = int(np.count_nonzero(self.floor))
        if self._hull[0] != count:  # recomputed only when a new floor cell came in
            rows, cols = np.nonzero(self.floor)
            points = np.stack([self._cx[rows, cols], self._cy[rows, cols]], axis=1)
            beyond = outside_hull(points, self._cx, self._cy, c.search_hull_area)
            self._hull = (count, beyond)
        beyond = self._hull[1]
        if beyond is None:
            return 1.0
        return np.where(beyond[win] <= c.search_hull_margin, 1.0, c.search_outside)

    def _shown_cells(self) -> list[tuple[str, int, int, float]]:
        """Every sighting cell at least the shown level: (colour, row, col, level), by colour,
        then row, then column."""
        if self._handed_out:
            return [
                (name, row, col, field[row, col])
                for name, field in sorted(self._sightings.items())
                for row, col in zip(*np.nonzero(field >= _SHOWN), strict=True)
            ]
        return [
            (name, row, col, level)
            for name in sorted(self._spots)
            for (row, col), level in sorted(self._levels(name).items())
            if level >= _SHOWN
        ]

    def state(
        self, pose: Pose, attraction: Attraction | None, color: str | None
    ) -> SceneMemoryState:
        """The published view: the looked field on a grid ``memory_shown_cell`` coarse over the
        cells worth showing, and every sighting cell above the shown level."""
        c = self.config
        k = max(1, round(c.memory_shown_cell / self.cell))
        m = self.n // k
        coarse = self._looked[: m * k, : m * k].reshape(m, k, m, k).max(axis=(1, 3))
        rows, cols = np.nonzero(coarse >= _SHOWN)
        r0, r1 = (int(rows.min()), int(rows.max()) + 1) if rows.size else (0, 0)
        c0, c1 = (int(cols.min()), int(cols.max()) + 1) if cols.size else (0, 0)
        grid = np.rint(coarse[r0:r1, c0:c1] * 100).astype(int)
        sightings = [
            Sighting(
                color=name,
                x=float(self._cx[row, col]),
                y=float(self._cy[row, col]),
                level=float(level),
            )
            for name, row, col, level in self._shown_cells()
        ]
        cell = self.cell * k
        return SceneMemoryState(
            header=UNSTAMPED,
            cell=cell,
            origin_x=self.origin + c0 * cell,
            origin_y=self.origin + r0 * cell,
            cols=c1 - c0,
            rows=r1 - r0,
            looked=grid.ravel().tolist(),
            sightings=sightings[: c.memory_shown_sightings],
            x=pose.x,
            y=pose.y,
            theta=pose.theta,
            searching=color or "",
            attracting=attraction is not None,
            attraction=attraction.direction if attraction is not None else 0.0,
            pull=attraction.strength if attraction is not None else 0.0,
            resets=self.resets,
        )
