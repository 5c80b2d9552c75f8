"""The static part of the world: walls, obstacles and ground patches.

Walls are boxes just outside the arena so that the inside is exactly width x depth. Ground
patches are floor paint only: they have no physics shape at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymunk

from nad.sim import layers
from nad.sim.geometry import circle_polygon, point_in_polygon, rectangle
from nad.sim.scenario import WALL_THICKNESS, ArenaSpec, ObstacleSpec, PatchSpec

CYLINDER_SIDES = 16
SCENERY_FRICTION = 0.5
PATCHES_KEPT = 256  # points patch_at keeps the answer for (the bricks' last places)


@dataclass(frozen=True)
class Prism:
    """A vertical prism on the floor: counter-clockwise footprint (k, 2) and a height."""

    name: str
    footprint: np.ndarray
    height: float
    color: str


class Patch:
    """A painted floor region (any simple polygon, counter-clockwise)."""

    def __init__(self, name: str, color: str, polygon: np.ndarray):
        self.name, self.color, self.polygon = name, color, polygon
        lo, hi = polygon.min(axis=0), polygon.max(axis=0)
        self._box = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
        self._points = [tuple(p) for p in polygon.tolist()]
        edges = np.roll(polygon, -1, axis=0) - polygon
        turns = (
            edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1]
            - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        )
        self.convex = bool(np.all(turns >= -1e-12))

    def contains(self, x: float, y: float) -> bool:
        x0, y0, x1, y1 = self._box
        return x0 <= x <= x1 and y0 <= y <= y1 and point_in_polygon(x, y, self._points)


class Arena:
    """Builds the static shapes into a space and keeps their geometry for drawing."""

    def __init__(
        self, spec: ArenaSpec, obstacles: tuple[ObstacleSpec, ...], patches: tuple[PatchSpec, ...]
    ):
        self.spec = spec
        self.obstacles = tuple(self._prism(o) for o in obstacles)
        self.obstacle_specs = obstacles
        self.patches = tuple(
            Patch(p.name, p.color, np.array(p.polygon, dtype=float)) for p in patches
        )
        w, d = spec.width, spec.depth
        # inner faces of the walls, counter-clockwise around the arena
        self.corners = np.array([(0.0, 0.0), (w, 0.0), (w, d), (0.0, d)])
        self._patch_at: dict[tuple[float, float], str | None] = {}

    @staticmethod
    def _prism(o: ObstacleSpec) -> Prism:
        if o.shape == "box":
            fp = rectangle(o.x, o.y, o.length, o.width, o.theta)
        else:
            fp = circle_polygon(o.x, o.y, o.radius, CYLINDER_SIDES)
        return Prism(o.name, fp, o.height, "obstacle")

    def add_to(self, space: pymunk.Space) -> dict[pymunk.Shape, str]:
        """Add walls and obstacles; returns each shape's description for error messages."""
        w, d, t = self.spec.width, self.spec.depth, WALL_THICKNESS
        body = space.static_body
        walls = (
            rectangle(w / 2, -t / 2, w + 2 * t, t, 0.0),
            rectangle(w / 2, d + t / 2, w + 2 * t, t, 0.0),
            rectangle(-t / 2, d / 2, t, d, 0.0),
            rectangle(w + t / 2, d / 2, t, d, 0.0),
        )
        shapes: list[pymunk.Shape] = []
        names: dict[pymunk.Shape, str] = {}
        s: pymunk.Shape
        for corners in walls:
            s = pymunk.Poly(body, [tuple(p) for p in corners])
            s.filter = layers.WALL_FILTER
            shapes.append(s)
            names[s] = "a wall"
        for o in self.obstacle_specs:
            if o.shape == "box":
                s = pymunk.Poly(
                    body, [tuple(p) for p in rectangle(o.x, o.y, o.length, o.width, o.theta)]
                )
            else:
                s = pymunk.Circle(body, o.radius, (o.x, o.y))
            s.filter = layers.OBSTACLE_FILTER
            shapes.append(s)
            names[s] = f"obstacle {o.name!r}"
        for s in shapes:
            s.friction = SCENERY_FRICTION
            s.elasticity = 0.0
        space.add(*shapes)
        return names

    def patch_at(self, x: float, y: float) -> str | None:
        """Name of the first ground patch containing the point, else None."""
        # the truth asks for every brick every tick, and most bricks stand still
        key = (x, y)
        if key in self._patch_at:
            return self._patch_at[key]
        found = next((p.name for p in self.patches if p.contains(x, y)), None)
        if len(self._patch_at) >= PATCHES_KEPT:
            self._patch_at.clear()
        self._patch_at[key] = found
        return found
