"""What motion control remembers of the scene: where the camera has looked, where colours were seen."""

from __future__ import annotations

from typing import ClassVar

import msgspec

from nad.bus_schemas.header import Message


class Sighting(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """One remembered sighting: a floor cell where a colour was seen.

    color: the colour (a brick's or a patch's).
    x, y:  the cell's centre in the odometry frame, m.
    level: the sighting field there, 0..1 (1: seen in this frame; it decays, and fades where
           the camera looks again without seeing the colour).
    """

    color: str
    x: float
    y: float
    level: float


class SceneMemoryState(Message, frozen=True, kw_only=True):
    """The scene memory, a coarse view (motion control publishes it at a low rate).

    cell:     side of a grid cell, m.
    origin_x, origin_y: odometry-frame corner of grid cell (row 0, col 0), m.
    cols, rows: grid size (only the part holding something is sent).
    looked:   the looked field per cell, 0..100 (% of fully looked at), row-major from row 0
              (low y), each row from low x.
    sightings: remembered sightings of every colour, strongest cells.
    x, y, theta: the robot's odometry pose, m and rad.
    searching: the colour a search now looks for ("" when no search runs).
    attracting: the memory's heading attractor acts on the search now.
    attraction: its direction in the odometry frame, rad (0 when not attracting).
    pull:     its strength, 0..1 (how one-sided the unexplored floor and sightings lie).
    resets:   how often the memory was reset (a new goal).
    """

    SCHEMA: ClassVar[str] = "nad.SceneMemoryState"
    cell: float
    origin_x: float
    origin_y: float
    cols: int
    rows: int
    looked: list[int]
    sightings: list[Sighting]
    x: float
    y: float
    theta: float
    searching: str = ""
    attracting: bool = False
    attraction: float = 0.0
    pull: float = 0.0
    resets: int = 0
