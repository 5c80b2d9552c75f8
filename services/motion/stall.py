"""Seeing that the robot is stuck: the wheels are driven, the view does not change.

A pushed brick that runs into something the IR cannot see past it (a post beyond the brick)
stops the robot, but the wheels slip and keep counting, so odometry still shows motion. The
camera does not: over a window of ``stall_window`` seconds in which the commands asked for a
clear change of pose, every landmark in view (bricks and patches not at the image's bottom edge,
except the pushed brick's colour) kept its bearing and distance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from nad.bus_schemas import Detection

View = dict[str, tuple[float, float]]  # colour -> (bearing, distance) of each usable landmark


def landmarks(detections: list[Detection], own_color: str | None) -> View:
    """The detections that tell motion from rest: visible, not cut by the image's bottom edge
    (their distance is the edge's, not theirs), and not the brick in the gripper."""
    return {
        d.color: (d.angle, d.distance)
        for d in detections
        if d.visible and not d.at_bottom and d.color != own_color
    }


@dataclass
class StallWatch:
    """Detects a stall: the commands turned or drove enough over a window but the landmarks in view
    stayed where they were."""

    window: float  # s
    bearing_tolerance: float  # rad a landmark may move in a window and still count as still
    distance_tolerance: float  # m
    min_turn: float  # rad the commands turned in the window for the view to have to change
    min_travel: float  # m the commands drove in the window for the view to have to change
    _start: float | None = None
    _reference: View = field(default_factory=dict)
    _turned: float = 0.0
    _travelled: float = 0.0

    def update(
        self, time: float, view: View | None, command: tuple[float, float], dt: float
    ) -> bool:
        """Feed one tick (``view`` None: no new frame); True when a window ends stalled."""
        self._turned += abs(command[1]) * dt
        self._travelled += abs(command[0]) * dt
        if view is None:
            return False
        if self._start is None:
            self._restart(time, view)
            return False
        if time - self._start < self.window:
            return False
        common = self._reference.keys() & view.keys()
        asked = self._turned >= self.min_turn or self._travelled >= self.min_travel
        still = bool(common) and all(
            abs(view[k][0] - self._reference[k][0]) <= self.bearing_tolerance
            and abs(view[k][1] - self._reference[k][1]) <= self.distance_tolerance
            for k in common
        )
        self._restart(time, view)
        return asked and still

    def reset(self) -> None:
        """Forget the window (the watch starts again with the next view)."""
        self._start, self._reference = None, {}
        self._turned = self._travelled = 0.0

    def _restart(self, time: float, view: View) -> None:
        self._start, self._reference = time, view
        self._turned = self._travelled = 0.0


@dataclass
class FeltObstacles:
    """Where a pushed brick was stopped: points just beyond its front, odometry frame, each
    with the time it was felt. Odometry slipped during the stall, but from the moment a point is
    placed it moves with the robot's own estimate, so its bearing and distance stay right."""

    points: list[tuple[float, float, float]] = field(default_factory=list)

    def feel(self, point: tuple[float, float], time: float) -> None:
        self.points.append((point[0], point[1], time))

    def forget_older_than(self, time: float) -> None:
        self.points = [p for p in self.points if p[2] >= time]
