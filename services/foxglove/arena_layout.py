"""What the scene draws of the static world, from a simulator scenario (none for a real robot)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from nad.sim.scenario import ObstacleSpec as Prism  # a box or a cylinder standing on the floor


@dataclass(frozen=True)
class PatchOutline:
    """A ground patch of the arena: its name, colour and polygon (m, world frame)."""

    name: str
    color: str
    polygon: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class ArenaLayout:
    """Arena ``width`` x ``depth`` (m) from the corner at the origin, walls outside it."""

    width: float
    depth: float
    wall_height: float
    wall_thickness: float
    obstacles: tuple[Prism, ...]
    patches: tuple[PatchOutline, ...]
    brick_sizes: dict[str, float]
    # scripted bodies by name, each at the origin: sim/truth says where it is
    movers: dict[str, Prism] = field(default_factory=dict)

    def walls(self) -> list[Prism]:
        w, d, t, h = self.width, self.depth, self.wall_thickness, self.wall_height
        return [
            box("south", w / 2, -t / 2, h, w + 2 * t, t),
            box("north", w / 2, d + t / 2, h, w + 2 * t, t),
            box("west", -t / 2, d / 2, h, t, d),
            box("east", w + t / 2, d / 2, h, t, d),
        ]


# what a mover shares with an obstacle: all but where it stands (sim/truth says that)
_SHAPE_FIELDS = tuple(f.name for f in fields(Prism) if f.name not in ("x", "y"))


def box(name: str, x: float, y: float, height: float, length: float, width: float) -> Prism:
    """An axis-aligned box centred on (x, y), ``length`` along x and ``width`` along y."""
    return Prism(name=name, shape="box", x=x, y=y, height=height, length=length, width=width)


def layout_from_scenario(name: str) -> ArenaLayout:
    """The layout of a scenario name or TOML file; raises ValueError / OSError as the loader."""
    from nad.sim.scenario import WALL_THICKNESS, load_scenario  # not sim.arena: no pymunk, numpy

    sc = load_scenario(name)
    obstacles = tuple(sc.obstacles)
    patches = tuple(PatchOutline(p.name, p.color, tuple(p.polygon)) for p in sc.patches)
    return ArenaLayout(
        sc.arena.width,
        sc.arena.depth,
        sc.arena.wall_height,
        WALL_THICKNESS,
        obstacles,
        patches,
        {b.name: b.size for b in sc.bricks},
        {
            m.name: Prism(**{f: getattr(m, f) for f in _SHAPE_FIELDS}, x=0.0, y=0.0)
            for m in sc.movers
        },
    )
