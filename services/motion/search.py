"""Where a search goes next: a region of the scene memory chosen by its utility (pure, no I/O).

The floor around the robot (robot frame, out to ``memory_radius``) is cut into ``search_sectors``
equal sectors of bearing. Each sector's worth is the floor in it still to look at (or the
remembered sightings of what is searched), every cell weighted by ``exp(-d / memory_reach)``
(near floor is cheaper to reach, and odometry drift makes far beliefs less sure), times the cost
of the turn toward it, ``exp(-|bearing| / turn_scale)`` (a pushing robot turns slowly, so its
scale is shorter). The best sector wins outright: unlike a resultant of all the floor, two
unexplored regions on opposite sides do not average out into a heading between them, onto floor
already seen. The chosen sector's weighted bearing (with its two neighbours', so that a region
on a sector's border is not split) becomes the search's heading attractor; its weighted distance
how far the wander goes.

Without a map the memory does not know the walls: floor beyond a wall, never looked at, would
attract as much as the arena's own. What the robot knows to be floor are the places it has been
and where it saw a brick or a patch (of any colour: they lie on the arena's floor); the arena is
convex, so the floor in their convex hull is the arena's. Unexplored floor farther than a margin
outside that hull weighs less (:func:`outside_hull`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SearchRegion:
    """A sector of floor chosen to search next, robot frame."""

    bearing: float  # rad, weighted mean bearing of the sector and its neighbours
    distance: float  # m, weighted mean distance of its weight
    share: float  # the chosen sector's share of the total weight (0..1)
    utility: float  # its weight times the turn's cost


def sector_of(bearing: np.ndarray, sectors: int) -> np.ndarray:
    """The sector index (0..sectors-1) of each bearing; sector 0 is centred straight ahead."""
    width = 2 * math.pi / sectors
    return np.floor((np.asarray(bearing) + width / 2) / width).astype(int) % sectors


def choose_region(
    weight: np.ndarray,
    bearing: np.ndarray,
    dist: np.ndarray,
    sectors: int,
    turn_scale: float,
) -> SearchRegion | None:
    """The sector with the highest utility: its summed ``weight`` times
    ``exp(-|centre bearing| / turn_scale)``; None when nothing weighs. ``weight``, ``bearing``
    (rad, robot frame) and ``dist`` (m) are arrays of the same shape, one entry a cell."""
    w = np.asarray(weight, dtype=float).ravel()
    total = float(w.sum())
    if total <= 1e-9:
        return None
    b, d = np.asarray(bearing, dtype=float).ravel(), np.asarray(dist, dtype=float).ravel()
    index = sector_of(b, sectors)
    mass = np.bincount(index, weights=w, minlength=sectors)
    centres = np.arange(sectors) * (2 * math.pi / sectors)
    off = np.abs((centres + math.pi) % (2 * math.pi) - math.pi)
    utility = mass * np.exp(-off / turn_scale)
    best = int(np.argmax(utility))  # ties: the lowest index, straight ahead or left first
    near = np.abs(((index - best + sectors // 2) % sectors) - sectors // 2) <= 1
    wn = w * near
    sx, cx = float((wn * np.sin(b)).sum()), float((wn * np.cos(b)).sum())
    picked = index == best
    distance = float((w[picked] * d[picked]).sum() / mass[best])
    return SearchRegion(
        math.atan2(sx, cx), distance, float(mass[best]) / total, float(utility[best])
    )


def outside_hull(
    points: np.ndarray, x: np.ndarray, y: np.ndarray, min_area: float
) -> np.ndarray | None:
    """How far each point (x, y) lies outside the convex hull of ``points`` (N x 2), m (<= 0
    inside); None when the hull is not there yet: fewer than three points, all on a line, or an
    area below ``min_area`` (a robot that drove one straight way knows no width)."""
    if len(points) < 3:
        return None
    # here, not at the top: scipy.spatial is a third of a second of every robot process's
    # start-up, and most runs never search
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except QhullError:
        return None
    if hull.volume < min_area:  # in 2-D, ConvexHull's volume is the area
        return None
    # Each facet's equation: unit outward normal (a, b) and offset c, a x + b y + c = distance.
    eq = hull.equations
    q = np.stack([np.asarray(x, dtype=float).ravel(), np.asarray(y, dtype=float).ravel()])
    beyond = (eq[:, :2] @ q + eq[:, 2:3]).max(axis=0)
    return beyond.reshape(np.shape(x))
