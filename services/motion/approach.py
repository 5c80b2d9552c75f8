"""Approaching a target that lies against something: a wall, a corner, a post (pure, no I/O).

Three additions to the approach's dynamics, all in the robot frame at phi = 0:

- **Line-up along the normal.** IR hits near the target that are not the target (sensors
  whose cone does not hold it) are kept for a while in the odometry frame: they trace what the
  target lies against. Their principal axis is the wall's line (two walls of a corner: the
  diagonal); its normal, toward the robot, is the way in, so the heading attractor first aims
  at a point ``approach_standoff`` out along it (like the ground's line-up), then straight at
  the target once the robot is within ``approach_lineup_angle`` of that line. A robot that came
  along the wall, its side sensors on it, would stall there, the target beside it at the
  grasp distance and the wall's repeller holding the heading against the attractor.
- **Repellers relaxed toward the target.** Near the target, an IR hit in the target's own
  direction and not nearer than its near face is the target or what it lies against: its
  repeller (and its share of the speed cap) is weighted down by a Gaussian of the angle
  between the sensor and the target's bearing. A dark brick reads low, its hit point beyond it
  (the IR curve is white paper's), so the mask around the target misses it; this does not.
- **Back off when stuck.** An approach whose target estimate and pose stay still for
  ``approach_stuck_window`` without reaching it backs off (``approach_backoff_time``) and
  approaches again: the line-up, now with the wall's hits known, leads in from a better angle.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

from nad.services.motion.config import MotionConfig
from nad.services.motion.obstacles import Obstacle, hit_point, wrap
from nad.services.motion.tracking import Pose

Point = tuple[float, float]


@dataclass
class _Still:
    """Where the watch began: the time and the target's estimate."""

    since: float
    distance: float
    bearing: float


class WallApproach:
    """The approach's shaping near what the target lies against; one per motion core."""

    def __init__(self, config: MotionConfig) -> None:
        self.config = config
        self._hits: deque[tuple[float, float, float]] = deque(maxlen=400)  # x, y, time (odometry)
        self._lined = False  # heading straight at the target (within the line-up angle)
        self._still: _Still | None = None
        self.aim: Point | None = None  # this tick's line-up point (robot frame), None: direct
        self.active = False  # an approach of the target is on this tick
        self._against = False  # the target lies against something (a normal was found)

    def reset(self) -> None:
        self._hits.clear()
        self._lined, self._still, self.aim = False, None, None

    # -- what the target lies against ---------------------------------------------------------
    def feel(self, pose: Pose, hits: list[Obstacle], target: Point | None, now: float) -> None:
        """Keep the IR hits near the target that cannot be the target itself."""
        c = self.config
        while self._hits and self._hits[0][2] < now - c.approach_hit_memory:
            self._hits.popleft()
        if target is None or math.hypot(*target) > c.approach_wall_range:
            return
        bearing = math.atan2(target[1], target[0])
        d = max(math.hypot(*target), 1e-6)
        cone = c.sensor_half_width + math.atan(c.object_half_depth * math.sqrt(2) / d)
        for ob in hits:
            if ob.clearance > c.approach_hit_clearance or abs(wrap(ob.direction - bearing)) <= cone:
                continue
            hx, hy = hit_point(ob, c)
            if math.hypot(hx - target[0], hy - target[1]) <= c.approach_wall_radius:
                self._hits.append((*pose.to_odometry(hx, hy), now))

    def normal(self, pose: Pose, target: Point) -> Point | None:
        """Unit vector (robot frame) out from what the target lies against, toward the robot;
        None when too few hits near it are known."""
        c = self.config
        tx, ty = pose.to_odometry(*target)
        pts = [
            pose.to_robot(x, y)
            for x, y, _ in self._hits
            if math.hypot(x - tx, y - ty) <= c.approach_wall_radius
        ]
        if (
            len(pts) < c.approach_wall_points
            or min(math.hypot(p[0] - target[0], p[1] - target[1]) for p in pts)
            > c.approach_touch_radius
        ):
            return None  # too little known, or nothing within the fingers' reach of the target
        mx = sum(p[0] for p in pts) / len(pts)
        my = sum(p[1] for p in pts) / len(pts)
        sxx = sum((p[0] - mx) ** 2 for p in pts) / len(pts)
        syy = sum((p[1] - my) ** 2 for p in pts) / len(pts)
        sxy = sum((p[0] - mx) * (p[1] - my) for p in pts) / len(pts)
        axis = 0.5 * math.atan2(2 * sxy, sxx - syy)  # principal axis of the hit points
        spread = math.sqrt(max(0.0, (sxx + syy) / 2 + math.hypot((sxx - syy) / 2, sxy)))
        if spread < c.approach_wall_spread:
            nx, ny = target[0] - mx, target[1] - my  # a compact cluster (a post): away from it
        else:
            nx, ny = -math.sin(axis), math.cos(axis)
            if nx * -target[0] + ny * -target[1] < 0:  # toward the robot's side
                nx, ny = -nx, -ny
        norm = math.hypot(nx, ny)
        return None if norm < 1e-9 else (nx / norm, ny / norm)

    # -- the heading's aim and the speed ------------------------------------------------------
    def lined_up_aim(self, pose: Pose, target: Point) -> Point | None:
        """The line-up point to steer at first (robot frame), or None: straight at the target."""
        c = self.config
        self.aim = None
        d = math.hypot(*target)
        n = self.normal(pose, target) if self.active and d <= c.approach_wall_range else None
        self._against = n is not None
        if n is None:
            self._lined = False
            return None
        cos = (-target[0] * n[0] - target[1] * n[1]) / max(d, 1e-9)
        angle = math.acos(max(-1.0, min(1.0, cos)))
        limit = c.approach_lineup_angle + (c.approach_lineup_hysteresis if self._lined else 0.0)
        self._lined = angle <= limit
        if self._lined:
            return None
        w = (target[0] + c.approach_standoff * n[0], target[1] + c.approach_standoff * n[1])
        self.aim = w
        return w

    def line_up_distance(self, target: Point) -> float | None:
        """The distance still to go while lining up (to the line-up point, then in), else None."""
        if self.aim is None:
            return None
        return math.hypot(*self.aim) + self.config.approach_standoff

    # -- repellers ----------------------------------------------------------------------------
    def relaxed(self, found: list[Obstacle], target: Point | None) -> list[Obstacle]:
        """The obstacles, those in the target's direction and not nearer than its near face
        weighted down (near the target only); lined up along the normal, also every hit on
        what the target lies against (within ``approach_wall_radius`` of it): the grasp
        brings the gripper that near it, and its repellers would hold the heading off the
        target at the grasp distance."""
        c = self.config
        if not self.active or target is None or math.hypot(*target) > c.approach_relax_range:
            return found
        bearing = math.atan2(target[1], target[0])
        near_face = math.hypot(*target) - c.object_half_depth - c.robot_radius
        out = []
        for ob in found:
            hx, hy = hit_point(ob, c)
            if self._lined and math.hypot(hx - target[0], hy - target[1]) <= c.approach_wall_radius:
                out.append(replace(ob, weight=0.0))
                continue
            toward = c.approach_relax_target or self._against
            if not toward or ob.clearance + c.approach_relax_margin < near_face:
                out.append(ob)
                continue
            off = wrap(ob.direction - bearing)
            w = 1.0 - math.exp(-0.5 * (off / c.approach_relax_width) ** 2)
            out.append(replace(ob, weight=ob.weight * w))
        return out

    # -- stuck --------------------------------------------------------------------------------
    def stuck(self, target: Point | None, reached: bool, now: float) -> bool:
        """The approach has not got on for ``approach_stuck_window``: the target's estimate
        (robot frame) stayed within ``approach_stuck_move`` / ``approach_stuck_turn``, and the
        target is not reached (odometry is not asked: a robot pressed into a wall slips)."""
        c = self.config
        if target is None or reached:
            self._still = None
            return False
        d, b = math.hypot(*target), math.atan2(target[1], target[0])
        s = self._still
        if (
            s is None
            or abs(d - s.distance) > c.approach_stuck_move
            or abs(wrap(b - s.bearing)) > c.approach_stuck_turn
        ):
            self._still = _Still(now, d, b)
            return False
        if now - s.since < c.approach_stuck_window:
            return False
        self._still, self._lined = None, False  # the next line-up without the hysteresis
        return True

    # -- one tick -----------------------------------------------------------------------------
    def update(
        self,
        pose: Pose,
        hits: list[Obstacle],
        target: Point | None,
        reached: bool,
        now: float,
    ) -> bool:
        """This tick's approach of ``target`` (robot frame; None: no approach of the target):
        feel what it lies against; True when stuck (the caller backs off)."""
        self.active = self.config.approach_walls and target is not None
        self.aim = None
        if not self.active:
            self._still, self._lined, self._against = None, False, False
            return False
        self.feel(pose, hits, target, now)
        return self.stuck(target, reached, now)
