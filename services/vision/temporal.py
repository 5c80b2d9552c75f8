"""Detections filtered over time: a small region must persist before it is reported.

A colour's region is reported at once when it is large (``confident_area_px`` or more: no
noise blob is that big once the frame is balanced and denoised), and otherwise only once a region
of that colour was seen in ``appear`` of the last ``window`` frames (this one included). A colour
that is no longer seen is dropped at once here: a stale bearing would steer the robot wrong
while it turns. A brick hidden inside the view is held by its selection field instead
(selection.py), flagged ``held`` so that motion takes no bearing from it.

On a real camera's stream (stamped frames; stills are taken one by one) a ground region must persist whatever its size, even with the filter
off: ``camera_ground_appear`` of the last ``camera_ground_window`` frames. A white wall under a
tinted lamp, or a lit brick's rim, passes a light colour's thresholds for a frame or two; one
such frame would send the robot (and its pushed brick) toward a patch that is not there, into a
wall. A real patch stays in view for many frames, so this delays it by two frames at most.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class TemporalConfig:
    """Persistence filter: a region smaller than ``confident_area_px`` is reported once its colour
    was seen in ``appear`` of the last ``window`` frames (off by default)."""

    enabled: bool = False
    appear: int = 2
    window: int = 3
    confident_area_px: int = 40
    camera_ground_appear: int = 3  # 0: camera frames' ground regions as any other region
    camera_ground_window: int = 4


class Persistence:
    """Per colour: the last ``window`` frames' sightings; :meth:`update` says what to report."""

    def __init__(self, config: TemporalConfig) -> None:
        self.config = config
        self._seen: dict[str, deque[bool]] = {}

    def update(self, name: str, area_px: int | None, camera_ground: bool = False) -> bool:
        """Take this frame's region of ``name`` (its area, None if absent); report it?
        ``camera_ground``: a ground colour on a real camera's frame (it must persist)."""
        c = self.config
        seen = self._seen.get(name)
        if seen is None:  # not setdefault: that builds a deque every call (6 a frame)
            seen = self._seen[name] = deque(maxlen=max(c.window, c.camera_ground_window))
        seen.append(area_px is not None)
        if area_px is None:
            return False
        if camera_ground and c.camera_ground_appear > 0:
            return sum(list(seen)[-c.camera_ground_window :]) >= c.camera_ground_appear
        if not c.enabled or area_px >= c.confident_area_px:
            return True
        return sum(list(seen)[-c.window :]) >= c.appear
