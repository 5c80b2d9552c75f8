"""The heading of a pushing turn, measured by the camera (pure, no I/O).

A robot turning with a brick between its open fingers sweeps the brick sideways across the
floor; the brick's friction holds the turn back while the wheels keep turning, so the encoders
count more turn than the robot makes (measured in the simulator: 40-70 % of the odometry's
turn is real, the rest slip; on a free floor without a brick, all of it). Two full turns of a
pushing search then leave the odometry's heading a full turn off, and every dead-reckoned
estimate (the ground patch seen before the brick was taken, the scene memory's sightings)
points the wrong way: the robot pushes the brick about, away from the patch.

The camera sees the turn as it is: a landmark in view (a brick or patch of another colour, not
cut by the image's bottom edge) moves by minus the robot's turn in bearing between two frames
(a turn on the spot has no parallax). Over frames whose odometry turned at least
``push_gain_frame_turn`` while pushing, the ratio of the turn seen (the median of the landmarks'
bearing changes) to the odometry's turn is summed until the odometry has turned
``push_gain_window``; the gain relaxes toward it by ``push_gain_rate``. Pushing, the pose then
turns by the gain times the odometry's turn (its translation stays the odometry's); otherwise
as the odometry says. Before any measurement the gain is ``push_turn_gain`` (0.5, the
simulator's pushing search turn; 1 trusts the odometry, as before this module). Pushing turns
slower than ``push_gain_turn_rate`` (the small corrections of a straight push) are not scaled.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field

from nad.bus_schemas import Detection
from nad.services.motion.config import MotionConfig
from nad.services.motion.obstacles import wrap
from nad.services.motion.tracking import Pose

Landmarks = dict[str, tuple[float, float]]  # colour -> (bearing, area) of each usable landmark


def turn_landmarks(detections: list[Detection], own_color: str | None) -> Landmarks:
    """Detections whose bearing tells a turn: visible, not at the image bottom, not the pushed
    brick's colour, with a finite angle."""
    return {
        d.color: (d.angle, d.area)
        for d in detections
        if d.visible
        and not d.held
        and not d.at_bottom
        and d.color != own_color
        and math.isfinite(d.angle)
        and d.area > 0
    }


@dataclass
class PushTurnGain:
    """The pose the core uses: the odometry's, with pushing turns scaled by the gain the camera
    measured. One per motion core."""

    config: MotionConfig
    gain: float = field(init=False)
    pose: Pose = field(default_factory=Pose)
    _raw: Pose | None = None  # the odometry pose of the tick before
    _frame_turn: float = 0.0  # rad the odometry turned, pushing, since the last frame
    _frame_pushing: bool = True  # pushing on every tick since the last frame
    _view: Landmarks | None = None  # the last frame's landmarks
    _sum_odometry: float = 0.0  # rad, frames summed toward the next measurement
    _sum_seen: float = 0.0
    samples: int = 0  # measurements taken (for tests and the log)
    _diverged: bool = False  # the pose has left the odometry's

    def __post_init__(self) -> None:
        self.gain = self.config.push_turn_gain

    def update(self, raw: Pose, pushing: bool, dt: float) -> Pose:
        """This tick's odometry pose in, the corrected pose out: a pushing turn (faster than
        ``push_gain_turn_rate``; the small corrections of a straight push are not scaled) turns
        by the gain times the odometry's turn. Until one is scaled by a gain other than 1 the
        pose is the odometry's itself, bit for bit."""
        prev, self._raw = self._raw, raw
        dth = 0.0 if prev is None else wrap(raw.theta - prev.theta)
        if pushing:
            self._frame_turn += dth
        else:
            self._frame_pushing = False
        turning = pushing and abs(dth) >= self.config.push_gain_turn_rate * dt
        if prev is None or not self._diverged and not (turning and self.gain != 1.0):
            self.pose = raw
            return raw
        self._diverged = True
        # the step's translation in the robot frame of the tick before, put at the corrected pose
        fx, fy = prev.to_robot(raw.x, raw.y)
        p = self.pose
        self.pose = Pose(*p.to_odometry(fx, fy), p.theta + (dth * self.gain if turning else dth))
        return self.pose

    def frame(self, detections: list[Detection], own_color: str | None) -> None:
        """A new camera frame: measure the turn since the last one from the landmarks."""
        c = self.config
        view = turn_landmarks(detections, own_color)
        before, self._view = self._view, view
        turned, whole = self._frame_turn, self._frame_pushing
        self._frame_turn, self._frame_pushing = 0.0, True
        if not c.push_turn_learn or before is None or not whole:
            return
        if abs(turned) < c.push_gain_frame_turn:
            return
        moves = [
            wrap(before[k][0] - view[k][0])
            for k in before.keys() & view.keys()
            if abs(view[k][1] - before[k][1]) <= c.push_gain_area_change * before[k][1]
        ]
        if not moves:
            return
        self._sum_odometry += turned
        self._sum_seen += statistics.median(moves)
        if abs(self._sum_odometry) < c.push_gain_window:
            return
        ratio = self._sum_seen / self._sum_odometry
        ratio = max(c.push_gain_min, min(c.push_gain_max, ratio))
        self.gain += c.push_gain_rate * (ratio - self.gain)
        self._sum_odometry = self._sum_seen = 0.0
        self.samples += 1
