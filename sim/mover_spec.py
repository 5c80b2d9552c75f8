"""A ``[[movers]]`` table and its checks: what a scenario file says of its scripted bodies.

Apart from their physics (sim/movers.py) so that reading a scenario imports neither numpy nor
pymunk: ``nad run``, the recorder and the console read scenarios without simulating them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import msgspec

from nad.services.runtime.config_file import Finite, one_of
from nad.sim.fields import NonEmpty, fail, span

if TYPE_CHECKING:
    import numpy as np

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
        from nad.sim.geometry import circle_polygon, rectangle  # numpy: only when drawn

        if self.shape == "box":
            return rectangle(0.0, 0.0, self.length, self.width, 0.0)
        return circle_polygon(0.0, 0.0, self.radius, CYLINDER_SIDES)

    @property
    def extent(self) -> float:
        """The footprint's largest distance from its centre (m)."""
        import numpy as np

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
