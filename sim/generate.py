"""Random scenario files: arenas nobody drew by hand, for testing the whole system.

``generate(seed, count, knobs)`` is pure and deterministic (the same seed and knobs give
byte-identical TOML); ``write_scenarios`` is the only function that touches the disk. An arena
is drawn item by item (patches, robot, target, obstacles, distractors), each item by rejection
sampling against the rules in sim/layout.py; then the whole arena is checked (placement property,
reachability). A failure redraws the arena, a bounded number of times. Every text is parsed
back and built into a ``World`` (which also refuses overlaps) before it is returned.
"""

from __future__ import annotations

import json
import math
import random
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import msgspec

from nad.sim.colors import BRICK_COLORS, PATCH_COLORS
from nad.sim.gripper import opening_for_width
from nad.sim.layout import (
    BRICK,
    GRASP_X,
    ROBOT_CLEAR,
    ROBOT_R,
    brick_clear,
    gripper_clear,
    in_view,
    line_blocked,
    obstacle_ok,
    off_patches,
    out_of_view,
    patches_apart,
    point_ahead,
    robot_clear,
    target_brick,
    task_reachable,
)
from nad.sim.placements import PLACEMENTS
from nad.sim.realism.spec import Realism
from nad.sim.scenario import (
    ArenaSpec,
    BrickSpec,
    CameraSpec,
    ObstacleSpec,
    PatchSpec,
    Scenario,
    TaskSpec,
    parse_scenario,
)

TILT = 0.45  # like the shipped tasks: the camera sees the floor to the far wall
PATCH_SIDE = 0.25
IN_VIEW_RANGE = (0.15, 0.55)  # far enough to fit the frame, near enough to cover some pixels
ITEM_TRIES = 300
ARENA_TRIES = 200
ARENA_SIDE = (0.6, 5.0)  # m: room for the patches and the robot, and within the scenario's limit


class GenerateError(ValueError):
    """No valid arena could be drawn; or ``option`` names the knob that is wrong."""

    def __init__(self, message: str, option: str | None = None):
        super().__init__(message)
        self.option = option


@dataclass(frozen=True)
class Knobs:
    """What a generated scenario varies: obstacle and distractor counts, target and ground
    colours, placement of the target and arm pose; ``check`` names a bad option."""

    obstacles: int = 1  # free-standing obstacles (walled-in adds its fence on top)
    distractors: int = 2  # bricks besides the target, colours cycling
    twins: int = 0  # more bricks of the target's own colour (the judge takes any)
    target: str = "random"  # red | green | blue | random
    ground: str = "random"  # lightgreen | lightblue | lightyellow | random
    placement: str = "anywhere"  # one of PLACEMENTS
    arm: str | None = None  # up | down | random; None: down (up for in-gripper)
    width: float = 1.0  # m, the arena's floor along x
    depth: float = 1.0  # m, along y

    def check(self) -> None:
        def bad(option: str, problem: str) -> GenerateError:
            return GenerateError(problem, option)

        if not 0 <= self.obstacles <= 10:
            raise bad("obstacles", f"must be 0..10, got {self.obstacles}")
        if not 0 <= self.distractors <= 10:
            raise bad("distractors", f"must be 0..10, got {self.distractors}")
        if not 0 <= self.twins <= 3:
            raise bad("twins", f"must be 0..3, got {self.twins}")
        for option, value, allowed in (
            ("target", self.target, (*BRICK_COLORS, "random")),
            ("ground", self.ground, (*PATCH_COLORS, "random")),
            ("placement", self.placement, PLACEMENTS),
            ("arm", self.arm, ("up", "down", "random", None)),
        ):
            if value not in allowed:
                raise bad(option, f"must be one of {', '.join(map(str, allowed))}, got {value!r}")
        for option, side in (("width", self.width), ("depth", self.depth)):
            if not ARENA_SIDE[0] <= side <= ARENA_SIDE[1]:
                raise bad(option, f"must be {ARENA_SIDE[0]:g}..{ARENA_SIDE[1]:g} m, got {side}")
        if self.placement == "behind-obstacle" and self.obstacles < 1:
            raise bad("obstacles", "behind-obstacle needs at least 1 obstacle (the blocking box)")
        forced = {"at-gripper": "down", "in-gripper": "up"}.get(self.placement)
        if forced and self.arm not in (None, "random", forced):
            raise bad(
                "arm",
                f"--placement {self.placement} starts with the arm {forced}, got --arm {self.arm}",
            )


@dataclass(frozen=True)
class Generated:
    """One generated scenario: its file name, its TOML text and the Scenario parsed back from it."""

    file_name: str
    text: str
    scenario: Scenario  # parsed back from ``text``


# ---- drawing -------------------------------------------------------------------------------
def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def _r(v: float) -> float:
    return round(v, 4) + 0.0  # + 0.0: no '-0.0' in the files


def _try(draw: Callable[[], object | None]):
    for _ in range(ITEM_TRIES):
        item = draw()
        if item is not None:
            return item
    return None


def _draw_patch(rng: random.Random, s: Scenario, color: str) -> Scenario | None:
    def one() -> Scenario | None:
        x0 = round(rng.uniform(0, s.arena.width - PATCH_SIDE), 2)
        y0 = round(rng.uniform(0, s.arena.depth - PATCH_SIDE), 2)
        x1, y1 = _r(x0 + PATCH_SIDE), _r(y0 + PATCH_SIDE)
        p = PatchSpec(color, color, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))
        return replace(s, patches=(*s.patches, p)) if patches_apart(p, s) else None

    return _try(one)


def _draw_robot(rng: random.Random, s: Scenario, arm: str, holding: str | None) -> Scenario | None:
    lo = ROBOT_R + ROBOT_CLEAR

    def one() -> Scenario | None:
        r = msgspec.structs.replace(
            s.robot,
            x=_r(rng.uniform(lo, s.arena.width - lo)),
            y=_r(rng.uniform(lo, s.arena.depth - lo)),
            theta=_r(rng.uniform(-math.pi, math.pi)),
            arm=1.0 if arm == "down" else 0.0,
            opening=opening_for_width(BRICK) if holding else 1.0,
            holding=holding,
        )
        c = replace(s, robot=r)
        return c if robot_clear(c) and gripper_clear(c) else None

    return _try(one)


def _polar(rng: random.Random, s: Scenario, dist: tuple[float, float], bearing: float):
    d, b = rng.uniform(*dist), rng.uniform(-bearing, bearing)
    return point_ahead(s.robot, d * math.cos(b), d * math.sin(b))


def _fence(t: BrickSpec, phi: float) -> tuple[ObstacleSpec, ...]:
    """Four bars closing a square ring 0.12 m inside around the brick."""
    inner, wide = 0.06, 0.02
    out = []
    for k in range(4):
        a = phi + k * math.pi / 2
        out.append(
            ObstacleSpec(
                f"fence-{k + 1}",
                "box",
                _r(t.x + (inner + wide / 2) * math.cos(a)),
                _r(t.y + (inner + wide / 2) * math.sin(a)),
                0.05,
                theta=_r(_wrap(a + math.pi / 2)),
                length=2 * (inner + wide),
                width=wide,
            )
        )
    return tuple(out)


def _blocker(rng: random.Random, s: Scenario, t: BrickSpec) -> ObstacleSpec:
    """A box across the line robot -> target, somewhere in its middle."""
    f = rng.uniform(0.45, 0.6)
    x, y = s.robot.x + f * (t.x - s.robot.x), s.robot.y + f * (t.y - s.robot.y)
    a = math.atan2(t.y - s.robot.y, t.x - s.robot.x) + math.pi / 2
    return ObstacleSpec(
        "blocker",
        "box",
        _r(x),
        _r(y),
        0.05,
        theta=_r(_wrap(a)),
        length=_r(rng.uniform(0.12, 0.2)),
        width=0.03,
    )


def _draw_target(rng: random.Random, s: Scenario, color: str, placement: str) -> Scenario | None:
    w, d, r = s.arena.width, s.arena.depth, s.robot

    def one() -> Scenario | None:
        theta = _r(rng.uniform(-math.pi / 2, math.pi / 2))
        if placement == "in-view":
            x, y = _polar(rng, s, IN_VIEW_RANGE, s.camera.hfov / 2)
        elif placement == "behind-obstacle":
            x, y = _polar(rng, s, (0.3, 0.6), math.pi)
        elif placement in ("at-gripper", "in-gripper"):
            (x, y), theta = point_ahead(r, GRASP_X), r.theta
        else:
            x, y = rng.uniform(0, w), rng.uniform(0, d)
        t = BrickSpec(color, color, _r(x), _r(y), theta)
        c = replace(s, bricks=(t,))
        extra: tuple[ObstacleSpec, ...] = ()
        if placement == "behind-obstacle":
            extra = (_blocker(rng, c, t),)
        elif placement == "walled-in":
            extra = _fence(t, rng.uniform(0, math.pi / 2))
        fence = tuple(o.name for o in extra) if placement == "walled-in" else ()
        if not (brick_clear(t, c) and off_patches(t, c) and robot_clear(c) and gripper_clear(c)):
            return None
        for o in extra:
            if not obstacle_ok(o, c, fence):
                return None
            c = replace(c, obstacles=(*c.obstacles, o))
        if placement == "in-view" and not in_view(c):
            return None
        if placement == "out-of-view" and not out_of_view(c):
            return None
        return c

    return _try(one)


def _draw_obstacle(rng: random.Random, s: Scenario, name: str, kind: str) -> Scenario | None:
    fence = tuple(o.name for o in s.obstacles if o.name.startswith("fence-"))

    def one() -> Scenario | None:
        x, y = _r(rng.uniform(0, s.arena.width)), _r(rng.uniform(0, s.arena.depth))
        if kind == "post":
            o = ObstacleSpec(name, "cylinder", x, y, 0.06, radius=_r(rng.uniform(0.02, 0.04)))
        else:
            o = ObstacleSpec(
                name,
                "box",
                x,
                y,
                0.05,
                theta=_r(rng.uniform(-math.pi / 2, math.pi / 2)),
                length=_r(rng.uniform(0.1, 0.25)),
                width=_r(rng.uniform(0.02, 0.04)),
            )
        return replace(s, obstacles=(*s.obstacles, o)) if obstacle_ok(o, s, fence) else None

    return _try(one)


def _draw_distractor(rng: random.Random, s: Scenario, name: str, color: str) -> Scenario | None:
    def one() -> Scenario | None:
        b = BrickSpec(
            name,
            color,
            _r(rng.uniform(0, s.arena.width)),
            _r(rng.uniform(0, s.arena.depth)),
            _r(rng.uniform(-math.pi / 2, math.pi / 2)),
        )
        c = replace(s, bricks=(*s.bricks, b))
        ok = brick_clear(b, c) and off_patches(b, c) and robot_clear(c) and gripper_clear(c)
        return c if ok else None

    return _try(one)


def _placement_holds(s: Scenario, placement: str) -> bool:
    if placement == "walled-in":
        return not task_reachable(s)  # the one arena that is unreachable on purpose
    if not task_reachable(s):
        return False
    return {"in-view": in_view, "out-of-view": out_of_view, "behind-obstacle": line_blocked}.get(
        placement, lambda _: True
    )(s)


def _distractor_names(target: str, n: int) -> list[tuple[str, str]]:
    others = [c for c in BRICK_COLORS if c != target]  # the target's colour stays unique
    out: list[tuple[str, str]] = []
    seen: dict[str, int] = {}
    for k in range(n):
        color = others[k % len(others)]
        seen[color] = seen.get(color, 0) + 1
        out.append((color if seen[color] == 1 else f"{color}-{seen[color]}", color))
    return out


def _draw_arena(
    rng: random.Random, base: Scenario, knobs: Knobs, target: str, arm: str
) -> Scenario | None:
    s: Scenario | None = base
    for color in PATCH_COLORS:
        s = s and _draw_patch(rng, s, color)
    holding = target if knobs.placement == "in-gripper" else None
    s = s and _draw_robot(rng, s, arm, holding)
    s = s and _draw_target(rng, s, target, knobs.placement)
    free_standing = knobs.obstacles - (knobs.placement == "behind-obstacle")  # blocker drawn
    kinds = [rng.choice(("post", "bar")) for _ in range(free_standing)]
    for k, kind in enumerate(kinds):
        s = s and _draw_obstacle(rng, s, f"{kind}-{k + 1}", kind)
    for name, color in _distractor_names(target, knobs.distractors):
        s = s and _draw_distractor(rng, s, name, color)
    for k in range(knobs.twins):  # drawn last: arenas without twins stay as they were
        s = s and _draw_distractor(rng, s, f"{target}-twin-{k + 1}", target)
    return s if s and _placement_holds(s, knobs.placement) else None


def _describe(s: Scenario, seed: int, index: int, knobs: Knobs) -> str:
    t, r = target_brick(s), s.robot
    dx, dy = t.x - r.x, t.y - r.y
    bearing = math.degrees(math.atan2(dy, dx) - r.theta)
    bearing = (bearing + 180) % 360 - 180
    others = [b.color for b in s.bricks if b is not t]
    obst = [o.name for o in s.obstacles]
    held = ", holding the target" if r.holding else ""
    return (
        f"Generated (seed {seed}, #{index}, placement {knobs.placement}): {t.color} brick, "
        f"goal ground {s.task.params['ground']}. Robot at ({r.x:.2f}, {r.y:.2f}) heading "
        f"{math.degrees(r.theta):.0f} deg, arm {'down' if r.arm > 0.5 else 'up'}{held}; target "
        f"{math.hypot(dx, dy):.2f} m away at bearing {bearing:+.0f} deg. Distractors: "
        f"{', '.join(others) or 'none'}. Obstacles: {', '.join(obst) or 'none'}."
    )


def draw_scenario(seed: int, index: int, knobs: Knobs = Knobs()) -> Scenario:
    """The index-th arena of this seed; it does not depend on how many are drawn."""
    knobs.check()
    rng = random.Random(f"nad-sim-generate/{seed}/{index}")
    target = rng.choice(BRICK_COLORS) if knobs.target == "random" else knobs.target
    ground = rng.choice(PATCH_COLORS) if knobs.ground == "random" else knobs.ground
    arm = {"at-gripper": "down", "in-gripper": "up"}.get(knobs.placement, knobs.arm or "down")
    arm = rng.choice(("up", "down")) if arm == "random" else arm
    name = f"gen-{seed}-{index:04d}"
    base = Scenario(
        name=name,
        seed=rng.randrange(2**32),
        camera=CameraSpec(tilt=TILT),
        arena=ArenaSpec(width=knobs.width, depth=knobs.depth),
        task=TaskSpec(params={"object": target, "ground": ground}),
    )
    for _ in range(ARENA_TRIES):
        s = _draw_arena(rng, base, knobs, target, arm)
        if s is not None:
            return replace(s, description=_describe(s, seed, index, knobs))
    raise GenerateError(
        f"{name}: no valid arena in {ARENA_TRIES} attempts with {knobs.obstacles} "
        f"obstacle(s), {knobs.distractors} distractor(s) and placement "
        f"{knobs.placement}; try fewer obstacles or distractors"
    )


# ---- TOML ----------------------------------------------------------------------------------
def _value(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string of ASCII is a valid TOML basic string
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def _table(header: str, fields: dict) -> str:
    lines = "".join(f"{k} = {_value(v)}\n" for k, v in fields.items() if v is not None)
    return f"\n{header}\n{lines}"


def scenario_toml(s: Scenario) -> str:
    """The scenario file text (only what a generated arena sets; the rest keeps its defaults)."""
    r, a = s.robot, s.arena
    top = (("name", s.name), ("description", s.description), ("seed", s.seed))
    out = "".join(f"{k} = {_value(v)}\n" for k, v in top)
    out += _table("[task]", {"goal": s.task.goal, "params": s.task.params})
    out += _table("[arena]", {"width": a.width, "depth": a.depth, "wall_height": a.wall_height})
    out += _table(
        "[robot]",
        {
            "x": r.x,
            "y": r.y,
            "theta": r.theta,
            "arm": r.arm,
            "opening": r.opening,
            "holding": r.holding,
        },
    )
    out += _table("[camera]", {"tilt": s.camera.tilt})
    for p in s.patches:
        (x0, y0), (x1, y1) = p.polygon[0], p.polygon[2]
        out += _table("[[patches]]", {"name": p.name, "color": p.color, "rect": [x0, y0, x1, y1]})
    for o in s.obstacles:
        shape = (
            {"radius": o.radius}
            if o.shape == "cylinder"
            else {"length": o.length, "width": o.width, "theta": o.theta}
        )
        out += _table(
            "[[obstacles]]",
            {"name": o.name, "shape": o.shape, "x": o.x, "y": o.y, **shape, "height": o.height},
        )
    for b in s.bricks:
        out += _table(
            "[[bricks]]", {"name": b.name, "color": b.color, "x": b.x, "y": b.y, "theta": b.theta}
        )
    if not s.realism.is_ideal():
        out += "\n" + s.realism.toml(
            f"realism drawn from profile {s.realism.profile!r} with this file's "
            f"seed: every value fixed"
        )
    return out


def generate_one(
    seed: int, index: int, knobs: Knobs = Knobs(), realism: Realism | None = None
) -> Generated:
    """Draw, write as TOML, parse it back and build the World (which refuses overlaps).
    ``realism``: a profile whose ranges are drawn from the arena's seed and written into its
    ``[realism]`` table (the arena itself does not depend on it)."""
    from nad.sim.world import World  # pymunk: only when really generating

    drawn = draw_scenario(seed, index, knobs)
    if realism is not None:
        drawn = replace(drawn, realism=realism.draw(drawn.seed))
    text = scenario_toml(drawn)
    file_name = f"gen-{seed}-{index:04d}.toml"
    scenario = parse_scenario(tomllib.loads(text), file_name)
    World(scenario)
    return Generated(file_name, text, scenario)


def generate(
    seed: int, count: int, knobs: Knobs = Knobs(), realism: Realism | None = None
) -> list[Generated]:
    return [generate_one(seed, i, knobs, realism) for i in range(count)]


def write_scenarios(
    out_dir: str | Path,
    seed: int,
    count: int,
    knobs: Knobs = Knobs(),
    progress: Callable[[int, Path, Generated], None] | None = None,
    realism: Realism | None = None,
) -> list[Path]:
    """Generate and write gen-<seed>-<index>.toml files into out_dir (created if missing)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(count):
        g = generate_one(seed, i, knobs, realism)
        path = out / g.file_name
        path.write_text(g.text, encoding="utf-8")
        paths.append(path)
        if progress is not None:
            progress(i, path, g)
    return paths
