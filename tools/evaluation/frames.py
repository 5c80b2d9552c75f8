"""Labelled camera frames of generated arenas, and how well a vision configuration does on them.

Frames are rendered by the simulator's camera from poses drawn around the arena (most of them
facing a brick or a patch). The simulator draws flat colours, so the ideal frame labels itself:
the default vision on it gives each colour's region (the truth), and the pixels of exactly the
floor's colour are the floor. A perturbed copy of the frame (camera effects) is what the
configuration under test sees; :func:`score` compares its regions with the truth.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import cv2
import numpy as np

from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.vision.core import VisionCore
from nad.sim.colors import BGR
from nad.sim.generate import Knobs, draw_scenario
from nad.sim.layers import ROBOT_FILTER
from nad.sim.world import World

MIN_TRUE_AREA = 20  # px: a smaller true region is a speck at the frame's edge, not counted


@dataclass
class LabelledFrame:
    """One evaluation frame: the ideal render, each colour's true mask, the plain-floor mask and
    the robot pose the camera saw it from."""

    ideal: np.ndarray  # the simulator's render, BGR
    truth: dict[str, np.ndarray]  # colour -> bool mask of its true region(s)
    floor: np.ndarray  # bool mask of plain floor (eroded off every edge)
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the camera's robot pose (x, y, theta)


def scene_frames(world: World, count: int, rng: random.Random) -> list[LabelledFrame]:
    """``count`` frames of ``world`` from drawn poses: 70 % facing a brick or a patch from
    0.1-0.6 m (within +-20 deg), the rest anywhere, heading anywhere."""
    arena = world.arena
    xs, ys = arena.corners[:, 0], arena.corners[:, 1]
    items = [(b.pose[0], b.pose[1]) for b in world.bricks]
    items += [tuple(np.mean(p.polygon, axis=0)) for p in arena.patches]
    bricks = world.visible_bricks()
    core = VisionCore()
    out: list[LabelledFrame] = []
    while len(out) < count:
        if items and rng.random() < 0.7:
            ix, iy = rng.choice(items)
            d, a = rng.uniform(0.1, 0.6), rng.uniform(-math.pi, math.pi)
            x, y = ix + d * math.cos(a), iy + d * math.sin(a)
            theta = a + math.pi + rng.uniform(-0.35, 0.35)
        else:
            x, y = rng.uniform(xs.min(), xs.max()), rng.uniform(ys.min(), ys.max())
            theta = rng.uniform(-math.pi, math.pi)
        if not (xs.min() + 0.05 < x < xs.max() - 0.05 and ys.min() + 0.05 < y < ys.max() - 0.05):
            continue
        if world.space.point_query_nearest((x, y), 0.04, ROBOT_FILTER):
            continue  # inside or against something: no robot stands there
        image = world.cam.render(x, y, theta, bricks)
        frame = label(core, image)
        frame.pose = (x, y, theta)
        out.append(frame)
    return out


def realistic(world: World, dt: float = CONTROL_TICK) -> Callable[[LabelledFrame], np.ndarray]:
    """The frame as the world's realism delivers it: its lighting, then its camera effects
    (one frame ``dt`` after the one before, not turning)."""
    effects = world.units[0].effects

    def apply(frame: LabelledFrame) -> np.ndarray:
        image = frame.ideal
        if world.lighting.active:
            image = world.lighting.apply(image, *world.cam.pose(*frame.pose))
        return effects.apply(image, dt, 0.0) if effects.active else image

    return apply


def label(core: VisionCore, image: np.ndarray) -> LabelledFrame:
    """The truth of an ideal frame: each colour's regions of at least MIN_TRUE_AREA pixels."""
    core.segment(image, keep_masks=True)
    truth = {}
    for name, mask in core.last_masks.items():
        n, lab, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        keep = np.zeros(mask.shape, bool)
        for i in range(1, n):
            if stats[i, cv2.CC_STAT_AREA] >= MIN_TRUE_AREA:
                keep |= lab == i
        truth[name] = keep
    floor = np.all(image == np.array(BGR["floor"], np.uint8), axis=2).astype(np.uint8)
    floor = cv2.erode(floor, np.ones((5, 5), np.uint8)) > 0
    return LabelledFrame(image, truth, floor)


@dataclass
class Score:
    """Per colour: frames it was truly visible in, found in, and falsely reported in."""

    visible: dict[str, int] = field(default_factory=dict)
    found: dict[str, int] = field(default_factory=dict)
    false: dict[str, int] = field(default_factory=dict)
    frames: int = 0
    floor_px: int = 0
    floor_false_px: int = 0

    def add(self, other: Score) -> None:
        for name in set(other.visible) | set(self.visible):
            for d, o in (
                (self.visible, other.visible),
                (self.found, other.found),
                (self.false, other.false),
            ):
                d[name] = d.get(name, 0) + o.get(name, 0)
        self.frames += other.frames
        self.floor_px += other.floor_px
        self.floor_false_px += other.floor_false_px

    @property
    def detection_rate(self) -> float:
        v = sum(self.visible.values())
        return sum(self.found.values()) / v if v else 1.0

    @property
    def floor_false_rate(self) -> float:
        return self.floor_false_px / self.floor_px if self.floor_px else 0.0

    @property
    def false_detections(self) -> int:
        return sum(self.false.values())

    def lines(self) -> list[str]:
        out = [f"{'colour':12s} {'visible':>7s} {'found':>6s} {'rate':>6s} {'false':>6s}"]
        for name in sorted(self.visible):
            v, f = self.visible[name], self.found.get(name, 0)
            rate = f"{100 * f / v:5.1f}%" if v else "    -"
            out.append(f"{name:12s} {v:7d} {f:6d} {rate:>6s} {self.false.get(name, 0):6d}")
        out.append(
            f"all: {100 * self.detection_rate:.1f} % found, {self.false_detections} false "
            f"detections in {self.frames} frames, floor pixels taken for a colour "
            f"{100 * self.floor_false_rate:.2f} %"
        )
        return out


def score(
    core: VisionCore,
    frames: Iterable[LabelledFrame],
    perturb: Callable[[LabelledFrame], np.ndarray] = lambda f: f.ideal,
) -> Score:
    """Run ``core`` on each (perturbed) frame in order and compare with the truth. A colour is
    found when its reported region's centroid lies in (2 px around) one of its true regions; a
    reported region of a colour with no true region there is a false detection."""
    s = Score()
    grow = np.ones((5, 5), np.uint8)
    for frame in frames:
        image = perturb(frame)
        regions = core.regions(image, keep_masks=True)
        s.frames += 1
        any_mask = np.zeros(frame.floor.shape, bool)
        for mask in core.last_masks.values():
            any_mask |= mask > 0
        s.floor_px += int(frame.floor.sum())
        s.floor_false_px += int((any_mask & frame.floor).sum())
        for name, true in frame.truth.items():
            region = regions.get(name)
            near = cv2.dilate(true.astype(np.uint8), grow) > 0
            hit = (
                region is not None
                and near[
                    min(int(round(region.centroid[1])), near.shape[0] - 1),
                    min(int(round(region.centroid[0])), near.shape[1] - 1),
                ]
            )
            if true.any():
                s.visible[name] = s.visible.get(name, 0) + 1
                s.found[name] = s.found.get(name, 0) + int(bool(hit))
            else:
                s.visible.setdefault(name, 0)
            if region is not None and not hit and region.area_px >= MIN_TRUE_AREA:
                s.false[name] = s.false.get(name, 0) + 1
    return s


def arena_world(
    seed: int, index: int, knobs: Knobs | None = None, realism: str | None = None
) -> World:
    """The index-th generated arena of ``seed`` (sim.generate), built under ``realism`` (a
    profile name or file, drawn from the arena's seed; None: ideal)."""
    return World(draw_scenario(seed, index, knobs or Knobs()), realism)


def inner_rect(mask: np.ndarray, min_half: int = 2) -> tuple[int, int, int, int] | None:
    """A square well inside ``mask`` (around its point furthest from the edge), as a person
    would mark a region with a rectangle; None when the region is too thin for one."""
    d = cv2.distanceTransform(np.pad(mask.astype(np.uint8), 1), cv2.DIST_L2, 3)[1:-1, 1:-1]
    y, x = np.unravel_index(int(np.argmax(d)), d.shape)
    r = int(d[y, x] * 0.7)
    if r < min_half or x < r or y < r:
        return None
    return int(x - r), int(y - r), 2 * r + 1, 2 * r + 1


def user_marks(frames: list[LabelledFrame], per_color: int = 5, floor_frames: int = 5):
    """Marks (services/vision/marks.py) a user would give for these frames: each colour in
    the ``per_color`` frames where it is largest, plain floor in ``floor_frames`` frames with
    much of it. Frames are referred to by position."""
    from nad.services.vision.marks import FLOOR, Mark

    marks: dict[int, list[Mark]] = {}
    names = list(frames[0].truth) if frames else []
    for name in names:
        best = sorted(range(len(frames)), key=lambda i: -int(frames[i].truth[name].sum()))
        for i in best[:per_color]:
            rect = inner_rect(frames[i].truth[name])
            if rect is not None:
                marks.setdefault(i, []).append(Mark(i, name, rect))
    floors = [i for i in range(len(frames)) if frames[i].floor.sum() > 800][:floor_frames]
    for i in floors:
        rect = inner_rect(frames[i].floor, 3)
        if rect is not None:
            marks.setdefault(i, []).append(Mark(i, FLOOR, rect))
    return marks
