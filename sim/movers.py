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
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import msgspec
import numpy as np
import pymunk

from nad.services.runtime.config_file import Finite, one_of
from nad.sim import layers
from nad.sim.fields import NonEmpty, ScenarioError, fail, span
from nad.sim.geometry import circle_polygon, rectangle

if TYPE_CHECKING:
    MoverShape = str
else:
    MoverShape = one_of(("box", "cylinder"))

CYLINDER_SIDES = 16  # as the arena's cylinders
MOVER_FRICTION = 0.5
Waypoint = tuple[Annotated[float, span(0.0, 1e6)], Finite, Finite]


class MoverFile(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A ``[[movers]]`` table as written; :func:`parse_movers` checks what depends on the rest."""

    shape: MoverShape
    path: Annotated[list[Waypoint], msgspec.Meta(min_length=1)]
    name: NonEmpty | None = None
    theta: Annotated[float, span(-2 * math.pi, 2 * math.pi)] = 0.0
    length: Annotated[float, span(0.0, 1.0, lo_open=True)] | None = None
    width: Annotated[float, span(0.0, 1.0, lo_open=True)] | None = None
    radius: Annotated[float, span(0.0, 0.5, lo_open=True)] | None = None
    height: Annotated[float, span(0.0, 1.0, lo_open=True)] = 0.08


@dataclass(frozen=True)
class MoverSpec:
    """A validated mover: its footprint (box ``length`` x ``width`` at ``theta``, or cylinder
    ``radius``), ``height`` and path ((t, x, y), ...) with strictly increasing times."""

    name: str
    shape: str
    height: float
    path: tuple[tuple[float, float, float], ...]
    theta: float = 0.0
    length: float = 0.0
    width: float = 0.0
    radius: float = 0.0

    def position(self, t: float) -> tuple[float, float]:
        """Where the path puts the mover's centre at time ``t`` (s)."""
        path = self.path
        if t <= path[0][0]:
            return path[0][1], path[0][2]
        for (t0, x0, y0), (t1, x1, y1) in zip(path, path[1:], strict=False):
            if t < t1:
                f = (t - t0) / (t1 - t0)
                return x0 + f * (x1 - x0), y0 + f * (y1 - y0)
        return path[-1][1], path[-1][2]

    def local_footprint(self) -> np.ndarray:
        """Counter-clockwise footprint (k, 2) around the centre, in the body's own frame."""
        if self.shape == "box":
            return rectangle(0.0, 0.0, self.length, self.width, 0.0)
        return circle_polygon(0.0, 0.0, self.radius, CYLINDER_SIDES)

    @property
    def extent(self) -> float:
        """The footprint's largest distance from its centre (m)."""
        return float(np.hypot(*self.local_footprint().T).max())


def parse_movers(
    tables: list[MoverFile], source: str, width: float, depth: float
) -> tuple[MoverSpec, ...]:
    """The movers of a file, each with its own size fields and every waypoint inside the arena."""
    return tuple(_mover(m, f"movers #{i + 1}", source, width, depth) for i, m in enumerate(tables))


def _mover(m: MoverFile, where: str, src: str, width: float, depth: float) -> MoverSpec:
    box = m.shape == "box"
    own, other = (("length", "width"), ("radius",)) if box else (("radius",), ("length", "width"))
    takes = "a box takes length, width" if box else "a cylinder takes radius"
    for key in other:
        if getattr(m, key) is not None:
            raise fail(src, where, key, f"not for shape = {m.shape!r}; {takes}")
    for key in own:
        if getattr(m, key) is None:
            raise fail(src, where, key, "missing (required)")
    times = [p[0] for p in m.path]
    if any(b <= a for a, b in zip(times, times[1:], strict=False)):
        raise fail(src, where, "path", f"times must increase strictly, got {times!r}")
    for t, x, y in m.path:
        if not (0.0 <= x <= width and 0.0 <= y <= depth):
            raise fail(
                src,
                where,
                "path",
                f"point [{t}, {x}, {y}] lies outside the arena; allowed: "
                f"x in [0, {width}], y in [0, {depth}]",
            )
    sizes = {k: getattr(m, k) for k in own}
    return MoverSpec(
        name=m.name or where,
        shape=m.shape,
        height=m.height,
        path=tuple((float(t), float(x), float(y)) for t, x, y in m.path),
        theta=m.theta,
        **sizes,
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


__all__ = ["MoverFile", "MoverSpec", "Mover", "Movers", "ScenarioError", "parse_movers"]
