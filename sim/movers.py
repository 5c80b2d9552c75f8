"""Scripted bodies (``[[movers]]``): boxes or cylinders moved along a path given in the scenario.

A mover is a pymunk kinematic body: the script, not the forces, sets where it is, so it pushes
robots and bricks aside and nothing pushes it. Its path is waypoints ``[t, x, y]`` (s of
simulated time, m): before the first time it stands at the first point, between two waypoints
it moves on the straight line at the constant speed that takes it from one to the next, after
the last it stands there. Each physics substep sets its velocity so that it lands exactly on
the path at the substep's end, so a run is deterministic in lockstep like the rest of the world
(no clock, no random numbers). Cameras draw it as an obstacle-grey prism and IR rays see it.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from nad.sim import layers
from nad.sim.fields import ScenarioError
from nad.sim.mover_spec import (
    CYLINDER_SIDES,
    MOVER_FRICTION,
    MoverFile,
    MoverSpec,
    parse_movers,
)


class Mover:
    """One scripted body in a space."""

    def __init__(self, spec: MoverSpec, space: pymunk.Space) -> None:
        self.spec = spec
        self.body = body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = spec.position(0.0)
        body.angle = spec.theta
        if spec.shape == "box":
            self.shape: pymunk.Shape = pymunk.Poly(body, [tuple(p) for p in spec.local_footprint()])
        else:
            self.shape = pymunk.Circle(body, spec.radius)
        self.shape.filter = layers.OBSTACLE_FILTER
        self.shape.friction = MOVER_FRICTION
        self.shape.elasticity = 0.0
        self._local = spec.local_footprint()
        space.add(body, self.shape)
        space.reindex_shapes_for_body(body)  # queries before the first step see it in place

    def before_substep(self, t: float, h: float) -> None:
        """Set the velocity that brings the body from where it is onto the path at ``t + h``."""
        x, y = self.spec.position(t + h)
        p = self.body.position
        self.body.velocity = ((x - p.x) / h, (y - p.y) / h)

    def footprint(self) -> np.ndarray:
        """Counter-clockwise footprint (k, 2) where the body is now (arena frame)."""
        p, a = self.body.position, self.body.angle
        c, s = math.cos(a), math.sin(a)
        rot = np.array([[c, s], [-s, c]])
        return self._local @ rot + (p.x, p.y)


class Movers:
    """Every mover of a world, stepped with it (``before_substep``) and drawn by its cameras."""

    def __init__(self, specs: tuple[MoverSpec, ...], space: pymunk.Space) -> None:
        self.items = [Mover(s, space) for s in specs]

    def __bool__(self) -> bool:
        return bool(self.items)

    def names(self) -> dict[pymunk.Shape, str]:
        """Each body's description for error messages."""
        return {m.shape: f"mover {m.spec.name!r}" for m in self.items}

    def before_substep(self, t: float, h: float) -> None:
        for m in self.items:
            m.before_substep(t, h)

    def prisms(self) -> list[tuple[np.ndarray, float]]:
        """(footprint, height) of every mover now, for a camera."""
        return [(m.footprint(), m.spec.height) for m in self.items]

    def poses(self) -> dict[str, tuple[float, float]]:
        """Each mover's centre now (m, arena frame)."""
        return {m.spec.name: (m.body.position.x, m.body.position.y) for m in self.items}


__all__ = [
    "CYLINDER_SIDES",
    "MoverFile",
    "MoverSpec",
    "Mover",
    "Movers",
    "ScenarioError",
    "parse_movers",
]
