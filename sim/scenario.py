"""Scenario files (TOML): what the arena holds and how the robot starts.

``load_scenario('task1a')`` reads ``sim/scenarios/task1a.toml``; a path reads that file.
Every problem (unknown field, wrong type, value out of range) raises :class:`ScenarioError`
naming the file, the field and what is allowed. The format is documented in sim/README.md.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import msgspec

from nad.bus_schemas.registry import ROBOT_NAME_PATTERN
from nad.bus_schemas.robot import (
    BODY_RADIUS,
    CAMERA_FORWARD,
    CAMERA_HEIGHT,
    CAMERA_HEIGHT_PX,
    CAMERA_HFOV,
    CAMERA_TILT,
    CAMERA_VFOV,
    CAMERA_WIDTH,
    MAX_WHEEL_SPEED,
)
from nad.services.runtime.config_file import Finite, one_of
from nad.sim.colors import BRICK_COLORS, PATCH_COLORS
from nad.sim.fields import (
    NonEmpty,
    ScenarioError,
    decode_scenario,
    fail,
    inside,
    read_toml_file,
    span,
)
from nad.sim.mover_spec import MoverFile, MoverSpec, parse_movers
from nad.sim.realism.spec import IDEAL, Realism, parse_realism

SCENARIO_DIR = Path(__file__).with_name("scenarios")


Angle = Annotated[float, span(-2 * math.pi, 2 * math.pi)]
Unit = Annotated[float, span(0.0, 1.0)]
Reading = Annotated[float, span(0.0, 1023.0)]

if TYPE_CHECKING:  # Literals built at run time: to the type checker, the str they hold
    BrickColor = str
    PatchColor = str
    ObstacleShape = str
else:
    BrickColor = one_of(BRICK_COLORS)
    PatchColor = one_of(PATCH_COLORS)
    ObstacleShape = one_of(("box", "cylinder"))


# Tables read as they are: msgspec checks their fields' types and ranges and refuses unknown ones.
class _Spec(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    pass


WALL_THICKNESS = 0.05  # m, the arena's walls (the simulator's bodies, the viewers' drawings)


class ArenaSpec(_Spec, frozen=True):
    """``[arena]``: floor width and depth and wall height (m)."""

    width: Annotated[float, span(0.2, 10.0)] = 1.0
    depth: Annotated[float, span(0.2, 10.0)] = 1.0
    wall_height: Annotated[float, span(0.005, 1.0)] = 0.05


@dataclass(frozen=True)
class ObstacleSpec:
    """A static box (``length`` along its own x, ``width`` along y) or cylinder (``radius``)."""

    name: str
    shape: str
    x: float
    y: float
    height: float
    theta: float = 0.0
    length: float = 0.0
    width: float = 0.0
    radius: float = 0.0


class BrickSpec(_Spec, frozen=True):
    """A ``[[bricks]]`` entry: name, colour, position (m), heading (rad), side (m) and mass (kg)."""

    name: NonEmpty
    color: BrickColor
    x: Finite
    y: Finite
    theta: Angle = 0.0
    size: Annotated[float, span(0.005, 0.045)] = 0.025  # must fit between the open fingers
    mass: Annotated[float, span(0.0, 1.0, lo_open=True)] = 0.01


@dataclass(frozen=True)
class PatchSpec:
    """A floor patch as built: name, colour and a counter-clockwise polygon (m, arena frame)."""

    name: str
    color: str
    polygon: tuple[tuple[float, float], ...]


class RobotSpec(_Spec, frozen=True):
    """``[robot]``: start pose (m, rad), arm (0 raised .. 1 lowered), finger opening (0..1), the
    brick it holds, and wheel speed (m/s) and acceleration (m/s^2) limits."""

    x: Finite = 0.5
    y: Finite = 0.5
    theta: Angle = 0.0
    arm: Unit = 0.0
    opening: Unit = 1.0
    holding: NonEmpty | None = None
    max_speed: Annotated[float, span(0.0, MAX_WHEEL_SPEED, lo_open=True)] = MAX_WHEEL_SPEED
    max_accel: Annotated[float, span(0.0, 100.0, lo_open=True)] = 4.0


class TaskSpec(_Spec, frozen=True):
    """What the arena is for: a default goal name (checked by the network, not here) and its
    parameters, e.g. {'object': 'green', 'ground': 'lightblue'}. Empty when the file has none."""

    goal: NonEmpty | None = None
    params: dict[str, NonEmpty] = msgspec.field(default_factory=dict)


class NamedRobotSpec(RobotSpec, kw_only=True, frozen=True):
    """One of several robots (``[[robots]]``): its name in the keys (``nad/<name>/...``) and its
    own task, which replaces the file's ``[task]`` for it when it names a goal."""

    name: (
        NonEmpty  # checked against ROBOT_NAME_PATTERN by parse_scenario, which says what is allowed
    )
    task: TaskSpec = TaskSpec()


class IRSpec(_Spec, frozen=True):
    """``[ir]``: scan period (s), relative signal noise, background range and noise (counts),
    cone (rad) and rays per sensor (odd)."""

    period: Annotated[float, span(0.0, 1.0, lo_open=True)] = 0.02
    noise: Annotated[float, span(0.0, 0.5)] = 0.02
    background: tuple[Reading, Reading] = (20.0, 50.0)
    background_noise: Annotated[float, span(0.0, 100.0)] = 3.0
    cone: Annotated[float, span(0.0, math.pi / 2)] = 0.35
    rays: Annotated[int, msgspec.Meta(ge=1, le=15)] = 3


Pixels = Annotated[int, msgspec.Meta(ge=8, le=4096)]


class CameraSpec(_Spec, frozen=True):
    """``[camera]``: image size (px), fields of view and tilt (rad), height and forward offset (m)."""

    image_width: Pixels = CAMERA_WIDTH
    image_height: Pixels = CAMERA_HEIGHT_PX
    hfov: Annotated[float, span(0.05, 3.0)] = CAMERA_HFOV
    vfov: Annotated[float, span(0.05, 3.0)] = CAMERA_VFOV
    height: Annotated[float, span(0.005, 1.0)] = CAMERA_HEIGHT
    tilt: Annotated[float, span(-1.5, 1.5)] = CAMERA_TILT
    forward: Annotated[float, span(-0.1, 0.1)] = CAMERA_FORWARD


class PhysicsSpec(_Spec, frozen=True):
    """``[physics]``: simulation substep (s) and floor friction coefficient of the bricks."""

    substep: Annotated[float, span(0.0005, 0.02)] = 0.005
    floor_friction: Annotated[float, span(0.0, 5.0)] = 0.4


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: arena, robot(s), sensors, obstacles, bricks, patches, task and
    realism, with the file it came from in ``source``."""

    name: str
    description: str = ""
    seed: int = 0
    arena: ArenaSpec = ArenaSpec()
    robot: RobotSpec = RobotSpec()
    ir: IRSpec = IRSpec()
    camera: CameraSpec = CameraSpec()
    physics: PhysicsSpec = PhysicsSpec()
    obstacles: tuple[ObstacleSpec, ...] = ()
    bricks: tuple[BrickSpec, ...] = ()
    patches: tuple[PatchSpec, ...] = ()
    task: TaskSpec = field(default_factory=TaskSpec)
    source: str = "<memory>"
    # ``[[robots]]``: every robot, the first also as ``robot``; empty for a single ``[robot]``
    robots: tuple[NamedRobotSpec, ...] = ()
    # ``[realism]``: the profile and overrides, undrawn (the World draws it from ``seed``)
    realism: Realism = IDEAL
    # ``[[movers]]``: scripted bodies moved along a path (sim/mover_spec.py, sim/movers.py)
    movers: tuple[MoverSpec, ...] = ()

    @property
    def robot_names(self) -> tuple[str, ...]:
        """The robots' names in the keys; empty when the file has one unnamed ``[robot]``."""
        return tuple(r.name for r in self.robots)

    @property
    def robot_specs(self) -> tuple[RobotSpec, ...]:
        return self.robots or (self.robot,)

    def task_of(self, name: str | None) -> TaskSpec:
        """A robot's task: its own when it names a goal, else the file's ``[task]``."""
        own = next((r.task for r in self.robots if r.name == name), None)
        return own if own is not None and own.goal is not None else self.task


# Tables whose fields depend on each other (the shape, rect or polygon): read here, then built.
class _Obstacle(_Spec, frozen=True):
    shape: ObstacleShape
    x: Finite
    y: Finite
    name: NonEmpty | None = None
    theta: Angle | None = None
    length: Annotated[float, span(0.0, 1.0, lo_open=True)] | None = None
    width: Annotated[float, span(0.0, 1.0, lo_open=True)] | None = None
    radius: Annotated[float, span(0.0, 0.5, lo_open=True)] | None = None
    height: Annotated[float, span(0.0, 1.0, lo_open=True)] = 0.05


class _Patch(_Spec, frozen=True):
    color: PatchColor
    name: NonEmpty | None = None
    rect: tuple[Finite, Finite, Finite, Finite] | None = None
    polygon: Annotated[tuple[tuple[Finite, Finite], ...], msgspec.Meta(min_length=3)] | None = None


class _File(_Spec, frozen=True):
    name: NonEmpty | None = None
    description: str = ""
    seed: Annotated[int, msgspec.Meta(ge=0, le=2**32 - 1)] = 0
    arena: ArenaSpec = ArenaSpec()
    robot: RobotSpec = RobotSpec()
    robots: list[NamedRobotSpec] = []
    ir: IRSpec = IRSpec()
    camera: CameraSpec = CameraSpec()
    physics: PhysicsSpec = PhysicsSpec()
    obstacles: list[_Obstacle] = []
    bricks: list[BrickSpec] = []
    patches: list[_Patch] = []
    movers: list[MoverFile] = []
    task: TaskSpec = TaskSpec()
    realism: dict[str, Any] = {}  # read by parse_realism, which names its fields in errors


def _obstacle(o: _Obstacle, where: str, src: str, arena: ArenaSpec) -> ObstacleSpec:
    inside(src, where, o.x, o.y, arena.width, arena.depth, 0.0)
    own, other = (
        (("length", "width"), ("radius",))
        if o.shape == "box"
        else (("radius",), ("length", "width", "theta"))
    )
    for key in other:
        if getattr(o, key) is not None:
            takes = (
                "a box takes length, width, theta"
                if o.shape == "box"
                else "a cylinder takes radius"
            )
            raise fail(
                src,
                where,
                key,
                f"only for shape = '{'cylinder' if o.shape == 'box' else 'box'}'; {takes}",
            )
    for key in own:
        if getattr(o, key) is None:
            raise fail(src, where, key, "missing (required)")
    sizes = {k: getattr(o, k) for k in own}
    theta = {"theta": o.theta or 0.0} if o.shape == "box" else {}
    return ObstacleSpec(
        name=o.name or where, shape=o.shape, x=o.x, y=o.y, height=o.height, **theta, **sizes
    )


def _patch(p: _Patch, where: str, src: str, arena: ArenaSpec) -> PatchSpec:
    if (p.rect is None) == (p.polygon is None):
        raise fail(
            src,
            where,
            None,
            "give exactly one of rect = [x0, y0, x1, y1] or polygon = [[x, y], ...]",
        )
    polygon: tuple[tuple[float, float], ...]
    if p.rect is not None:
        x0, y0, x1, y1 = p.rect
        if not (x0 < x1 and y0 < y1):
            raise fail(
                src,
                where,
                "rect",
                f"must be [x0, y0, x1, y1] with x0 < x1 and y0 < y1 (m), got {list(p.rect)!r}",
            )
        polygon = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
    else:
        assert p.polygon is not None  # exactly one of rect, polygon: checked above
        polygon = p.polygon
    key = "rect" if p.rect is not None else "polygon"
    for px, py in polygon:
        if not (0.0 <= px <= arena.width and 0.0 <= py <= arena.depth):
            raise fail(
                src,
                where,
                key,
                f"corner ({px}, {py}) lies outside the arena; allowed: "
                f"x in [0, {arena.width}], y in [0, {arena.depth}]",
            )
    area2 = sum(
        a[0] * b[1] - b[0] * a[1] for a, b in zip(polygon, polygon[1:] + polygon[:1], strict=True)
    )
    if abs(area2) < 1e-9:
        raise fail(src, where, "polygon", "has zero area")
    if area2 < 0:  # keep every polygon counter-clockwise
        polygon = polygon[::-1]
    return PatchSpec(name=p.name or p.color, color=p.color, polygon=polygon)


def _held_at_placeholder(data: Any) -> Any:
    """``data`` with the held bricks' x, y replaced: the world puts a held brick at the grasp
    point, so what the file says of them is ignored and not checked."""
    if not isinstance(data, dict) or not isinstance(data.get("bricks"), list):
        return data
    robots = data.get("robots")
    tables = [data.get("robot"), *(robots if isinstance(robots, list) else [])]
    held = {t.get("holding") for t in tables if isinstance(t, dict)} - {None}
    bricks = [
        {**b, "x": 0.0, "y": 0.0} if isinstance(b, dict) and b.get("name") in held else b
        for b in data["bricks"]
    ]
    return {**data, "bricks": bricks}


def parse_scenario(data: dict, source: str = "<memory>", name: str | None = None) -> Scenario:
    """Validate a decoded TOML document and build the :class:`Scenario`."""
    file = decode_scenario(_held_at_placeholder(data), _File, source)
    arena = file.arena
    tables = _robot_tables(file, source, "robot" in data)
    for where, r in tables:
        inside(source, where, r.x, r.y, arena.width, arena.depth, BODY_RADIUS)
    bricks = _bricks(file, tables, source)
    patches = tuple(
        _patch(p, f"patches #{i + 1}", source, arena) for i, p in enumerate(file.patches)
    )
    obstacles = tuple(
        _obstacle(o, f"obstacles #{i + 1}", source, arena) for i, o in enumerate(file.obstacles)
    )
    movers = parse_movers(file.movers, source, arena.width, arena.depth)
    _unique_names(source, bricks=bricks, patches=patches, obstacles=obstacles, movers=movers)
    for where, r in tables:
        if r.holding is not None and r.holding not in {b.name for b in bricks}:
            raise fail(
                source,
                where,
                "holding",
                f"no brick named {r.holding!r}; "
                f"allowed: {', '.join(b.name for b in bricks) or 'no bricks defined'}",
            )
    _check_ir(file.ir, source)
    realism = parse_realism(data["realism"], source) if "realism" in data else IDEAL
    return Scenario(
        name=file.name or name or Path(source).stem,
        description=file.description,
        seed=file.seed,
        realism=realism,
        arena=arena,
        robot=tables[0][1],
        robots=tuple(file.robots),
        ir=file.ir,
        camera=file.camera,
        physics=file.physics,
        obstacles=obstacles,
        bricks=tuple(bricks),
        patches=patches,
        task=file.task,
        source=source,
        movers=movers,
    )


def _bricks(file: _File, tables: list[tuple[str, RobotSpec]], source: str) -> list[BrickSpec]:
    """The bricks, each inside the arena; one a robot holds (``holding``) at that robot's place."""
    arena = file.arena
    holders = {r.holding: r for _, r in tables if r.holding is not None}
    bricks = []
    for i, b in enumerate(file.bricks):
        if b.name in holders:
            b = msgspec.structs.replace(b, x=holders[b.name].x, y=holders[b.name].y)
        else:
            inside(source, f"bricks #{i + 1}", b.x, b.y, arena.width, arena.depth, b.size / 2)
        bricks.append(b)
    return bricks


def _unique_names(
    source: str, **tables: Sequence[BrickSpec | PatchSpec | ObstacleSpec | MoverSpec]
) -> None:
    """No two items of one table (bricks, patches, obstacles) of the same name."""
    for kind, items in tables.items():
        names = [item.name for item in items]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            raise ScenarioError(
                f"{source}: [{kind}] field 'name': {dup!r} is used twice; names must be unique"
            )


def _check_ir(ir: IRSpec, source: str) -> None:
    low, high = ir.background
    if low > high:
        raise fail(
            source,
            "ir",
            "background",
            f"must be [low, high] with 0 <= low <= high <= 1023, got {list(ir.background)!r}",
        )
    if ir.rays % 2 == 0:
        raise fail(
            source, "ir", "rays", f"must be odd (one ray on the sensor's axis), got {ir.rays}"
        )


def _robot_tables(file: _File, source: str, has_robot: bool) -> list[tuple[str, RobotSpec]]:
    """(table name for errors, spec) of every robot: one ``[robot]`` or the ``[[robots]]``."""
    if has_robot and file.robots:
        raise ScenarioError(
            f"{source}: give either one [robot] table or [[robots]] entries, not both"
        )
    if not file.robots:
        return [("robot", file.robot)]
    for i, r in enumerate(file.robots):
        if not re.fullmatch(ROBOT_NAME_PATTERN, r.name):
            raise fail(
                source,
                f"robots #{i + 1}",
                "name",
                f"must be a robot name of up to 32 letters, digits, "
                f"'_' or '-' (it is a key segment, nad/<name>/...), got {r.name!r}",
            )
    names = [r.name for r in file.robots]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise ScenarioError(
            f"{source}: [robots] field 'name': {dup!r} is used twice; names must be unique"
        )
    held = [r.holding for r in file.robots if r.holding is not None]
    twice = next((h for h in held if held.count(h) > 1), None)
    if twice is not None:
        raise ScenarioError(
            f"{source}: [robots] field 'holding': brick {twice!r} is held by two robots"
        )
    return [(f"robots #{i + 1}", r) for i, r in enumerate(file.robots)]


def scenario_path(path_or_name: str | Path) -> Path:
    """A bare name such as 'task1a' means sim/scenarios/task1a.toml; anything else is a path."""
    text = str(path_or_name)
    if "/" not in text and "\\" not in text and not text.endswith(".toml"):
        return SCENARIO_DIR / f"{text}.toml"
    return Path(text)


def available_scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def load_scenario(path_or_name: str | Path) -> Scenario:
    path = scenario_path(path_or_name)
    data = read_toml_file(path, ScenarioError, "scenario", ("scenarios", available_scenarios()))
    return parse_scenario(data, str(path), path.stem)
