"""Detections filtered over time: a small region must persist before it is reported.

A colour's region is reported at once when it is large (``confident_area_px`` or more: no
noise blob is that big once the frame is balanced and denoised), and otherwise only once a region
of that colour was seen in ``appear`` of the last ``window`` frames (this one included). A colour
that is no longer seen is dropped at once here: a stale bearing would steer the robot wrong
while it turns. A brick hidden inside the view is held by its selection field instead
(selection.py), flagged ``held`` so that motion takes no bearing from it.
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


class Persistence:
    """Per colour: the last ``window`` frames' sightings; :meth:`update` says what to report."""

    def __init__(self, config: TemporalConfig) -> None:
        self.config = config
        self._seen: dict[str, deque[bool]] = {}

    def update(self, name: str, area_px: int | None) -> bool:
        """Take this frame's region of ``name`` (its area, None if absent); report it?"""
        c = self.config
        seen = self._seen.setdefault(name, deque(maxlen=c.window))
        seen.append(area_px is not None)
        if area_px is None:
            return False
        if not c.enabled or area_px >= c.confident_area_px:
            return True
        return sum(seen) >= c.appear
