"""The simulated world: a pure core stepped by ``World.step(commands, dt)``.

No bus, no wall clock: time advances only by the ``dt`` passed in, physics runs in substeps of
``physics.substep`` inside each step, and all randomness (IR noise) comes from the scenario's
seed. Same scenario + same command sequence + same read calls => same results, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pymunk
from pymunk._chipmunk import lib

from nad.bus_schemas import BrickTruth, CameraModel, Odometry, Pose2D
from nad.services.camera.core import frozen
from nad.sim import layers
from nad.sim.arena import Arena
from nad.sim.bricks import Brick
from nad.sim.camera import BrickView, Camera, shading_light
from nad.sim.geometry import wrap_angle
from nad.sim.gripper import ARM_ON_FLOOR, Gripper
from nad.sim.ir import IRArray, Scan
from nad.sim.movers import Movers
from nad.sim.realism.camera_effects import DROPPED, FRESH, LATE, CameraEffects
from nad.sim.realism.lighting import Lighting
from nad.sim.realism.link import Link
from nad.sim.realism.spec import Realism, load_realism
from nad.sim.robot import DiffDrive
from nad.sim.scenario import Scenario, ScenarioError, load_scenario

GRIPPER_ACTIONS = ("open", "close", "hold")


@dataclass(frozen=True)
class Commands:
    """What the robot is told. ``arm`` / ``gripper`` None (or 'hold') keep the previous command."""

    left: float = 0.0
    right: float = 0.0
    arm: float | None = None
    gripper: str | None = None

    def __post_init__(self):
        if self.gripper is not None and self.gripper not in GRIPPER_ACTIONS:
            raise ValueError(
                f"Commands.gripper must be one of {', '.join(GRIPPER_ACTIONS)} or None, "
                f"got {self.gripper!r}"
            )


class Frame(NamedTuple):
    """A camera frame as delivered: the image, its model, when it was taken (ns of sim time)
    and its fate (``fresh``, ``late``: taken a tick before; ``dropped``: the last one again)."""

    image: np.ndarray
    model: CameraModel
    taken_ns: int
    fate: str = FRESH


class RobotUnit:
    """One robot in the world: its base, gripper and IR array, with its sensor caches."""

    def __init__(
        self,
        name: str | None,
        index: int,
        filters: layers.RobotLayers,
        drive: DiffDrive,
        ir: IRArray,
    ):
        self.name, self.index, self.filters, self.drive, self.ir = name, index, filters, drive, ir
        self.gripper: Gripper  # made once every brick is in the space
        self.scan: Scan | None = None
        self.scan_ns = 0
        self.frame: tuple[np.ndarray, CameraModel] | None = None
        self.frame_ns = -1
        self.effects: CameraEffects
        self.link: Link[Commands] | None = None
        self.previous: Frame | None = None  # the frame rendered before the current one
        self.delivered: Frame | None = None  # the last frame camera_frame() delivered
        self.delivered_ns = -1


class World:
    """The arena with one robot (``[robot]``) or several (``[[robots]]``). The single-robot API
    (``robot``, ``gripper_unit``, ``proximity()``, ...) is the first robot's; every sensor read
    takes ``robot=`` (a name) for another one."""

    def __init__(self, scenario: Scenario, realism: Realism | str | Path | None = None):
        """``realism``: a Realism, a profile name or path instead of the scenario's ``[realism]``
        (None: the scenario's own); drawn from the scenario's seed (``self.realism``)."""
        self.scenario = scenario
        base = scenario.realism if realism is None else load_realism(realism)
        self.realism = real = base.draw(scenario.seed)
        self.space = space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.collision_slop = 0.0002  # the default 0.1 is meant for pixels, not metres
        space.iterations = 15
        self.arena = Arena(scenario.arena, scenario.obstacles, scenario.patches)
        self._static_names = self.arena.add_to(space)
        specs = scenario.robot_specs
        # one RNG per robot, spawned in order: the first robot's is the one a single robot gets
        seeds = np.random.SeedSequence(scenario.seed).spawn(len(specs))
        self.units: list[RobotUnit] = []
        for i, spec in enumerate(specs):
            filters = layers.RobotLayers.of_group(layers.ROBOT_GROUP + i)
            drive = DiffDrive(spec, space, filters, real.wheels, scenario.seed, i)
            ir = IRArray(scenario.ir, np.random.default_rng(seeds[i]), real.ir)
            unit = RobotUnit(getattr(spec, "name", None), i, filters, drive, ir)
            if not real.is_ideal("link"):
                unit.link = Link(real.link, scenario.seed, i)
            self.units.append(unit)
        self.movers = Movers(scenario.movers, space)
        self._static_names.update(self.movers.names())
        mu = scenario.physics.floor_friction
        self.bricks = [Brick(b, space, mu) for b in scenario.bricks]
        for unit, spec in zip(self.units, specs, strict=True):
            unit.gripper = Gripper(unit.drive.body, space, spec.arm, spec.opening, unit.filters)
            if spec.holding is not None:
                unit.gripper.hold_at_grasp_point(self.brick(spec.holding))
        first = self.units[0]
        self.robot, self.gripper_unit, self.ir = first.drive, first.gripper, first.ir
        self._check_overlaps()
        self.cam = Camera(scenario.camera, self.arena, shading_light(real.lighting.shading_turn))
        m = self.cam.model
        for u in self.units:
            u.effects = CameraEffects(real.camera, scenario.seed, u.index, m.fx)
        self.lighting = Lighting(
            real.lighting,
            scenario.seed,
            scenario.arena.width,
            scenario.arena.depth,
            self.cam.size,
            (m.fx, m.fy, m.cx, m.cy),
        )
        self._reflect = self._reflectances() if not real.is_ideal("ir") else None
        self.substep = scenario.physics.substep
        self._time_ns = 0
        self.steps = 0
        self._ir_period_ns = round(scenario.ir.period * 1e9)
        # each brick's last truth and the pose it was made from (frozen: shared while it
        # stands still, as most bricks do most ticks)
        self._brick_truths: dict[Brick, tuple[tuple[float, float, float, bool], BrickTruth]] = {}

    @property
    def names(self) -> tuple[str | None, ...]:
        """The robots' names (None for the one robot of a ``[robot]`` scenario)."""
        return tuple(u.name for u in self.units)

    def unit(self, robot: str | None = None) -> RobotUnit:
        """The robot named ``robot``; None: the first."""
        if robot is None:
            return self.units[0]
        for u in self.units:
            if u.name == robot:
                return u
        raise KeyError(f"no robot named {robot!r}; robots: {', '.join(str(n) for n in self.names)}")

    def _check_overlaps(self) -> None:
        """A robot or brick placed inside something would be shot out by the solver: refuse."""
        names: dict[pymunk.Shape, str] = {
            u.drive.shape: "the robot" if u.name is None else f"robot {u.name!r}"
            for u in self.units
        }
        names.update({b.shape: f"brick {b.name!r}" for b in self.bricks})
        names.update(self._static_names)
        held = {u.gripper.held for u in self.units}
        movers = [u.drive.shape for u in self.units] + [
            b.shape for b in self.bricks if b not in held
        ]
        for shape in movers:
            for hit in self.space.shape_query(shape):
                other = hit.shape
                if other not in names or other.body is shape.body:
                    continue  # the gripper's own fingers may start around a brick
                depth = min((-p.distance for p in hit.contact_point_set.points), default=0.0)
                if depth > 1e-4:
                    assert shape.body is not None  # every mover's shape is on its body
                    p = shape.body.position
                    raise ScenarioError(
                        f"{self.scenario.source}: {names[shape]} at ({p.x:.3f}, {p.y:.3f}) "
                        f"overlaps {names[other]}; move one of them"
                    )

    def _reflectances(self) -> dict[pymunk.Shape, float]:
        """Each shape's IR reflectance relative to the white paper of the IR calibration."""
        ir = self.realism.ir
        out = {
            shape: ir.reflect_wall if name == "a wall" else ir.reflect_obstacle
            for shape, name in self._static_names.items()
        }
        for b in self.bricks:
            out[b.shape] = getattr(ir, f"reflect_{b.color}")
        for u in self.units:
            out[u.drive.shape] = ir.reflect_robot
        return out

    @classmethod
    def from_scenario(
        cls, path_or_name: str | Path, realism: Realism | str | Path | None = None
    ) -> World:
        """A shipped scenario by name ('task1a') or a TOML file by path; ``realism`` as for
        the constructor."""
        return cls(load_scenario(path_or_name), realism)

    # ---- time -------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._time_ns / 1e9

    @property
    def time_ns(self) -> int:
        return self._time_ns

    def step(self, commands: Commands | Mapping[str | None, Commands], dt: float) -> None:
        """Apply the commands (one Commands for the first robot, or robot name -> Commands;
        a robot left out keeps its last ones) and advance the world by dt seconds. Under a
        realism link delay the commands act ``delay`` steps (plus jitter) after they are given."""
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        given = {None: commands} if isinstance(commands, Commands) else commands
        arrived = {self.unit(name).index: c for name, c in given.items()}
        for u in self.units:
            if u.link is not None:  # the link delays what was sent, in order
                if u.index in arrived:
                    u.link.send(self.steps, arrived.pop(u.index))
                c = u.link.arrived(self.steps)
                if c is not None:
                    arrived[u.index] = c
            u.drive.new_tick()
        for index, c in arrived.items():
            u = self.units[index]
            u.drive.set_command(c.left, c.right)
            if c.arm is not None:
                u.gripper.command_arm(c.arm)
            if c.gripper in ("open", "close"):
                u.gripper.command_fingers(c.gripper)
        n = max(1, round(dt / self.substep))
        self._substeps(dt / n, n)
        self._time_ns += round(dt * 1e9)
        self.steps += 1

    def _substeps(self, h: float, n: int) -> None:
        """``n`` physics substeps of ``h``: movers, grippers and wheels, then the space, each.
        Once no mover moves and every gripper has settled (it stays so: only a command or its
        own update changes that) only the wheels are left between two space steps."""
        space, movers, t0 = self.space, self.movers, self._time_ns / 1e9
        # a settled gripper's update returns at once on every substep (commands come before)
        parts = [(None if u.gripper.settled() else u.gripper, u.drive) for u in self.units]
        k, moving = 0, bool(movers)
        while k < n and (moving or any(g is not None for g, _ in parts)):
            if moving:
                movers.before_substep(t0 + k * h, h)
            for gripper, drive in parts:
                if gripper is not None:
                    gripper.update(h, self.bricks)
                drive.before_step(h)
            _space_steps(space, h)
            parts = [(None if g is None or g.settled() else g, d) for g, d in parts]
            k += 1
        if k < n:  # the rest of the tick: only the wheels between two space steps
            _space_steps(space, h, n - k, [drive for _, drive in parts])

    # ---- sensors (robot: a name, None = the first robot) ----------------------------------------
    def scan(self, robot: str | None = None) -> Scan:
        """The latest IR scan; a new one is taken at most once per sensor period."""
        u = self.unit(robot)
        if u.scan is None or self._time_ns - u.scan_ns >= self._ir_period_ns:
            u.scan = u.ir.scan(self.space, u.drive.body, u.filters.ir_query, self._reflect)
            u.scan_ns = self._time_ns
        return u.scan

    @property
    def last_scan(self) -> Scan | None:
        """The first robot's most recent scan without taking a new one (for pictures)."""
        return self.units[0].scan

    def proximity(self, robot: str | None = None) -> tuple[list[int], list[float]]:
        """IR values (0-1023, larger = nearer) and sensor angles (rad, robot frame)."""
        s = self.scan(robot)
        return list(s.values), list(s.angles)

    def odometry(self, robot: str | None = None) -> Odometry:
        return self.unit(robot).drive.odometry()

    def encoder_pulses(self) -> tuple[int, int]:
        """The encoders' whole-pulse counts (left, right), as the serial firmware reports them."""
        left, right = self.robot.pulses
        return left, right

    def gripper(self, robot: str | None = None) -> tuple[float, float, bool]:
        """(arm 0 raised..1 lowered, opening 0 closed..1 open, object between the fingers)."""
        g = self.unit(robot).gripper
        return g.arm, g.opening, g.object_present(self.bricks)

    def camera(self, robot: str | None = None) -> tuple[np.ndarray, CameraModel]:
        """Camera frame (H, W, 3) uint8 BGR and the model it was rendered with."""
        image, model = self._frame_now(self.unit(robot))
        return image.copy(), model

    def _frame_now(self, u: RobotUnit) -> tuple[np.ndarray, CameraModel]:
        """This instant's render of robot ``u``'s camera, made once, read-only (``frozen``)."""
        if u.frame is None or u.frame_ns != self._time_ns:
            x, y, theta = u.drive.pose
            others = [o.drive.pose for o in self.units if o is not u]
            # the camera's shared frame (read-only): lighting and effects make new ones
            image = self.cam.render(
                x, y, theta, self.visible_bricks(), others, self.movers.prisms()
            )
            if self.lighting.active:
                image = self.lighting.apply(image, *self.cam.pose(x, y, theta))
            if u.effects.active:
                dt = (self._time_ns - u.frame_ns) / 1e9 if u.frame_ns >= 0 else 0.0
                image = u.effects.apply(image, dt, u.drive.body.angular_velocity)
            if self.lighting.active or u.effects.active:
                image = frozen(image)  # no one can write to it: camera_frame hands it out
            if u.frame is not None:
                u.previous = Frame(u.frame[0], u.frame[1], u.frame_ns)
            u.frame, u.frame_ns = (image, self.cam.model), self._time_ns
        return u.frame

    def camera_frame(self, robot: str | None = None, copy: bool = True) -> Frame:
        """The frame the camera delivers now, with when it was taken: this instant's, or with
        the realism's drop / late rates the previous render (late: taken a tick before) or
        the last delivered frame again (dropped). Decided once per instant. ``copy=False``:
        the world's own image, read-only (``frozen``: camera_image publishes it uncopied)."""
        u = self.unit(robot)
        image, model = self._frame_now(u)
        if u.delivered is None or u.delivered_ns != self._time_ns:
            fate = u.effects.deliver()
            if fate == LATE and u.previous is not None:
                frame = u.previous._replace(fate=LATE)
            elif fate == DROPPED and u.delivered is not None:
                frame = u.delivered._replace(fate=DROPPED)
            else:
                frame = Frame(image, model, self._time_ns)
            u.delivered, u.delivered_ns = frame, self._time_ns
        d = u.delivered
        return d._replace(image=d.image.copy()) if copy else d

    def visible_bricks(self) -> list[BrickView]:
        """Bricks on the floor, plus a grasped one while the arm holds it low (a raised brick
        is above the camera's view)."""
        raised = {u.gripper.held for u in self.units if u.gripper.arm <= ARM_ON_FLOOR}
        out = []
        for b in self.bricks:
            if b in raised:
                continue
            x, y, a = b.pose
            out.append((b.name, x, y, a, b.size, b.color))
        return out

    # ---- ground truth ------------------------------------------------------------------------
    def brick(self, name: str) -> Brick:
        for b in self.bricks:
            if b.name == name:
                return b
        raise KeyError(f"no brick named {name!r}; bricks: {', '.join(b.name for b in self.bricks)}")

    def robot_pose(self, robot: str | None = None) -> Pose2D:
        x, y, theta = self.unit(robot).drive.pose
        return Pose2D(x=x, y=y, theta=wrap_angle(theta))

    def truth(self, robot: str | None = None) -> tuple[Pose2D, list[BrickTruth], str | None]:
        """A robot's pose, every brick (grasped: by this robot) and the brick it holds."""
        held = self.unit(robot).gripper.held
        bricks, made = [], self._brick_truths
        for b in self.bricks:
            x, y, a = b.pose
            key = (x, y, a, b is held)
            last = made.get(b)
            if last is None or last[0] != key:  # moved (or grasped) since: a new one
                pose = Pose2D(x=x, y=y, theta=wrap_angle(a))
                truth = BrickTruth(
                    name=b.name,
                    color=b.color,
                    pose=pose,
                    grasped=b is held,
                    patch=self.arena.patch_at(x, y),
                )
                last = made[b] = (key, truth)
            bricks.append(last[1])
        return self.robot_pose(robot), bricks, held.name if held else None

    def contacts(self, robot: str | None = None) -> int:
        """Number of shapes the robot (body, palm, fingers) is touching right now."""
        body = self.unit(robot).drive.body
        touching: set[int] = set()

        def count(arbiter: pymunk.Arbiter) -> None:
            for s in arbiter.shapes:
                if s.body is not body:
                    touching.add(id(s))

        body.each_arbiter(count)
        return len(touching)


def _space_steps(
    space: pymunk.Space, h: float, n: int = 1, drives: Sequence[DiffDrive] = ()
) -> None:
    """``n`` times each drive's ``before_step(h)``, then ``space.step(h)``, without pymunk's
    Python bookkeeping when there is none to do (9 steps a tick; pymunk's wrapper costs several
    times Chipmunk's own step of this small world): the same ``cpSpaceStep`` under the same
    lock, taken once for the ``n`` steps (between them only the wheels' Python runs, which
    touches no space; one drive counts its substeps itself, ``DiffDrive.substeps``). Bodies
    added since the last step (pymunk checks their mass) go through ``space.step``; nothing
    here adds, removes or registers a post-step callback during a step (no collision
    handlers), which is checked."""
    if space._bodies_to_check or space.threaded:
        for _ in range(n):
            for drive in drives:
                drive.before_step(h)
            space.step(h)
        return
    space._locked = True
    try:
        if len(drives) == 1:
            drives[0].substeps(h, n, lib.cpSpaceStep, space._space)
        else:
            for _ in range(n):
                for drive in drives:
                    drive.before_step(h)
                lib.cpSpaceStep(space._space, h)
        space._removed_shapes.clear()
    finally:
        space._locked = False
    if space._add_later or space._remove_later or space._post_step_callbacks:
        raise RuntimeError("a callback queued space changes during a step: use space.step")
