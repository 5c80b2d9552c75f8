"""Bus messages -> Foxglove messages (the foxglove-sdk types). Pure: no I/O, no state.

Frames: ``world`` (the arena: origin at a corner, x right, y up; for a robot without a simulator,
its odometry frame), ``robot`` (x forward, y left, z up, on the floor), and the camera's optical
frame (named by the image's ``frame_id``: x right, y down, z along the view).
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace
from typing import Any

from foxglove.messages import (
    ArrowPrimitive,
    CameraCalibration,
    CircleAnnotation,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    ImageAnnotations,
    LinePrimitive,
    LinePrimitiveLineType,
    Log,
    LogLevel,
    Point2,
    Point3,
    Pose,
    Quaternion,
    RawImage,
    SceneEntity,
    SpherePrimitive,
    TextAnnotation,
    TextPrimitive,
    Timestamp,
    TriangleListPrimitive,
    Vector3,
)

from nad.bus_schemas import (
    CameraImage,
    CameraModel,
    Detections,
    LogLine,
    MotionState,
    Proximity,
    SimTruth,
)
from nad.bus_schemas.robot import BODY_RADIUS
from nad.services.foxglove.arena_layout import ArenaLayout, Prism, box
from nad.services.foxglove.geometry import (
    Quat,
    camera_mount,
    pinhole,
    rgba_from_bgr,
    triangulate,
    yaw_quat,
)
from nad.sim.colors import BGR

WORLD, ROBOT = "world", "robot"
ROBOT_HEIGHT = 0.03  # m, the body's drawn height
IR_RANGE = 0.06  # m, how far a ray is drawn for a reading of 0 (nothing seen)
IR_FULL_SCALE = 1023
_LEVELS = {
    "debug": LogLevel.Debug,
    "info": LogLevel.Info,
    "warning": LogLevel.Warning,
    "error": LogLevel.Error,
    "critical": LogLevel.Fatal,
}


def stamp(ns: int) -> Timestamp:
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


@functools.lru_cache(maxsize=256)  # Foxglove's messages are immutable: one per colour, shared
def color(name: str, alpha: float = 1.0) -> Color:
    r, g, b, a = rgba_from_bgr(BGR.get(name, (200, 200, 200)), alpha)
    return Color(r=r, g=g, b=b, a=a)


def pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, q: Quat = (0.0, 0.0, 0.0, 1.0)) -> Pose:
    return Pose(
        position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])
    )


def robot_transform(ns: int, x: float, y: float, theta: float) -> FrameTransform:
    """world -> robot, from the ground truth or the odometry pose."""
    qx, qy, qz, qw = yaw_quat(theta)
    return FrameTransform(
        timestamp=stamp(ns),
        parent_frame_id=WORLD,
        child_frame_id=ROBOT,
        translation=Vector3(x=x, y=y, z=0.0),
        rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
    )


def camera_transform(ns: int, model: CameraModel, frame_id: str) -> FrameTransform:
    """robot -> camera optical frame, from the camera model's mounting."""
    (x, y, z), (qx, qy, qz, qw) = camera_mount(model.forward, model.height, model.tilt)
    return FrameTransform(
        timestamp=stamp(ns),
        parent_frame_id=ROBOT,
        child_frame_id=frame_id,
        translation=Vector3(x=x, y=y, z=z),
        rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
    )


def calibration(
    ns: int, model: CameraModel, width: int, height: int, frame_id: str
) -> CameraCalibration:
    """The pinhole model as CameraCalibration (no distortion: the model has none)."""
    k, r, p = pinhole(model.fx, model.fy, model.cx, model.cy)
    return CameraCalibration(
        timestamp=stamp(ns),
        frame_id=frame_id,
        width=width,
        height=height,
        distortion_model="plumb_bob",
        D=[0.0] * 5,
        K=k,
        R=r,
        P=p,
    )


def raw_image(img: CameraImage) -> RawImage:
    """The frame as foxglove.RawImage, stamped with its own timestamp (as its annotations are)."""
    return RawImage(
        timestamp=Timestamp(sec=img.timestamp.sec, nsec=img.timestamp.nsec),
        frame_id=img.frame_id,
        width=img.width,
        height=img.height,
        encoding=img.encoding,
        step=img.step,
        data=bytes(img.data),
    )


def image_annotations(image_ns: int, dets: Detections, model: CameraModel) -> ImageAnnotations:
    """A circle and a label where vision found each visible colour: the centroid's column at the
    region's lower bound. ``image_ns`` is the image's own timestamp, so the panel pairs them."""
    t = stamp(image_ns)
    circles, texts = [], []
    for d in dets.detections:
        if not d.visible:
            continue
        u = model.cx - model.fx * math.tan(d.angle)
        v = float(d.bottom_row) if d.bottom_row >= 0 else model.cy
        c = color(d.color)
        circles.append(
            CircleAnnotation(
                timestamp=t,
                position=Point2(x=u, y=v),
                diameter=10.0,
                thickness=2.0,
                outline_color=c,
                fill_color=color(d.color, 0.3),
            )
        )
        role = "" if d.role == "none" else f" ({d.role})"
        texts.append(
            TextAnnotation(
                timestamp=t,
                position=Point2(x=u + 6, y=v - 6),
                text=f"{d.color}{role} {d.distance:.2f} m",
                font_size=10.0,
                text_color=c,
                background_color=Color(r=0, g=0, b=0, a=0.5),
            )
        )
    return ImageAnnotations(timestamp=t, circles=circles, texts=texts)


def log(ns: int, line: LogLine) -> Log:
    return Log(
        timestamp=stamp(ns),
        level=_LEVELS.get(line.level, LogLevel.Unknown),
        message=line.message,
        name=line.name,
        file=line.file,
        line=line.line,
    )


# ---- scene entities ---------------------------------------------------------------------------


def _cube(b: Prism, c: Color, z0: float = 0.0) -> CubePrimitive:
    p = pose(b.x, b.y, z0 + b.height / 2, yaw_quat(b.theta))
    return CubePrimitive(pose=p, size=Vector3(x=b.length, y=b.width, z=b.height), color=c)


def _cylinder(b: Prism, c: Color) -> CylinderPrimitive:
    p = pose(b.x, b.y, b.height / 2, yaw_quat(b.theta))
    return CylinderPrimitive(
        pose=p,
        size=Vector3(x=2 * b.radius, y=2 * b.radius, z=b.height),
        bottom_scale=1.0,
        top_scale=1.0,
        color=c,
    )


def arena_entity(ns: int, layout: ArenaLayout) -> SceneEntity:
    """Floor, walls, obstacles and ground patches, in the world frame."""
    floor = box("floor", layout.width / 2, layout.depth / 2, 0.002, layout.width, layout.depth)
    cubes = [_cube(floor, color("floor"), -0.002)]
    cubes += [_cube(w, color("wall")) for w in layout.walls()]  # walls are boxes
    cylinders: list[CylinderPrimitive] = []
    _add_prisms(layout.obstacles, color("obstacle"), cubes, cylinders)
    triangles = []
    for p in layout.patches:
        pts = [Point3(x=x, y=y, z=0.001) for x, y in p.polygon]
        triangles.append(
            TriangleListPrimitive(
                pose=pose(), points=pts, color=color(p.color), indices=triangulate(list(p.polygon))
            )
        )
    texts = [
        TextPrimitive(
            pose=pose(
                sum(x for x, _ in p.polygon) / len(p.polygon),
                sum(y for _, y in p.polygon) / len(p.polygon),
                0.01,
            ),
            billboard=True,
            font_size=12.0,
            scale_invariant=True,
            color=Color(r=0.1, g=0.1, b=0.1, a=1.0),
            text=p.name,
        )
        for p in layout.patches
    ]
    return _in_world(
        ns, "arena", cubes=cubes, cylinders=cylinders, triangles=triangles, texts=texts
    )


def _add_prisms(prisms, c: Color, cubes: list, cylinders: list) -> None:
    for o in prisms:
        if o.shape == "cylinder":
            cylinders.append(_cylinder(o, c))
        else:
            cubes.append(_cube(o, c))


def mover_entities(ns: int, truth: SimTruth, layout: ArenaLayout | None) -> list[SceneEntity]:
    """One entity per scripted mover (``mover/<name>``) where the truth puts it, its shape the
    scenario's (none without the scenario's layout)."""
    out = []
    for m in truth.movers:
        shape = layout.movers.get(m.name) if layout is not None else None
        if shape is not None:
            cubes: list[CubePrimitive] = []
            cylinders: list[CylinderPrimitive] = []
            _add_prisms([replace(shape, x=m.x, y=m.y)], color("obstacle"), cubes, cylinders)
            out.append(_in_world(ns, f"mover/{m.name}", cubes=cubes, cylinders=cylinders))
    return out


def _in_world(ns: int, id: str, **primitives: Any) -> SceneEntity:
    """An entity in the world frame (the arena, a brick)."""
    return SceneEntity(timestamp=stamp(ns), frame_id=WORLD, id=id, **primitives)


def _on_robot(ns: int, id: str, **primitives: Any) -> SceneEntity:
    """An entity locked to the robot frame: it moves with the robot."""
    return SceneEntity(timestamp=stamp(ns), frame_id=ROBOT, id=id, frame_locked=True, **primitives)


def brick_entities(ns: int, truth: SimTruth, sizes: dict[str, float]) -> list[SceneEntity]:
    """One entity per brick (``brick/<name>``) at its true pose, in the world frame."""
    out = []
    for b in truth.bricks:
        s = sizes.get(b.name, 0.025)
        cube = CubePrimitive(
            pose=pose(b.pose.x, b.pose.y, s / 2, yaw_quat(b.pose.theta)),
            size=Vector3(x=s, y=s, z=s),
            color=color(b.color),
        )
        out.append(_in_world(ns, f"brick/{b.name}", cubes=[cube]))
    return out


@functools.cache
def _robot_primitives() -> dict[str, list]:
    """The body and its heading, the same in every scene (Foxglove's messages are immutable)."""
    body = CylinderPrimitive(
        pose=pose(0, 0, ROBOT_HEIGHT / 2),
        size=Vector3(x=2 * BODY_RADIUS, y=2 * BODY_RADIUS, z=ROBOT_HEIGHT),
        bottom_scale=1.0,
        top_scale=1.0,
        color=Color(r=0.25, g=0.25, b=0.3, a=0.9),
    )
    arrow = ArrowPrimitive(
        pose=pose(0, 0, ROBOT_HEIGHT + 0.002),
        shaft_length=0.035,
        shaft_diameter=0.006,
        head_length=0.015,
        head_diameter=0.014,
        color=Color(r=1.0, g=0.6, b=0.0, a=1.0),
    )
    return {"cylinders": [body], "arrows": [arrow]}


def robot_entity(ns: int) -> SceneEntity:
    """The body and its heading, locked to the robot frame."""
    return _on_robot(ns, "robot", **_robot_primitives())


def ir_entity(ns: int, prox: Proximity) -> SceneEntity:
    """A ray per IR sensor, shorter and redder the nearer what it sees (raw reading, not metres)."""
    lines = [_ir_line(v, a) for v, a in zip(prox.values, prox.angles, strict=False)]
    return _on_robot(ns, "ir", lines=lines)


# one ray per reading and angle, made once: a sensor's readings repeat (Foxglove's messages are
# immutable, so one object serves every scene that shows it)
@functools.lru_cache(maxsize=4096)
def _ir_line(value: int, angle: float) -> LinePrimitive:
    near = min(max(value, 0), IR_FULL_SCALE) / IR_FULL_SCALE
    r0, r1 = BODY_RADIUS, BODY_RADIUS + IR_RANGE * (1 - near) + 0.003
    ca, sa = math.cos(angle), math.sin(angle)
    pts = [Point3(x=r0 * ca, y=r0 * sa, z=0.01), Point3(x=r1 * ca, y=r1 * sa, z=0.01)]
    return LinePrimitive(
        type=LinePrimitiveLineType.LineList,
        pose=_origin(),
        thickness=0.002,
        points=pts,
        color=Color(r=near, g=1 - near, b=0.1, a=0.9),
    )


@functools.cache
def _origin() -> Pose:
    """The identity pose (one object: Foxglove's messages are immutable)."""
    return pose()


def _seen_at(distance: float, bearing: float, z: float) -> Pose:
    """The pose (robot frame) of what is seen ``distance`` away at ``bearing``, ``z`` high."""
    return pose(distance * math.cos(bearing), distance * math.sin(bearing), z)


def estimate_entity(
    ns: int, motion: MotionState | None, target_color: str | None, ground_color: str | None
) -> SceneEntity:
    """Where motion control believes the target object and ground are (robot frame)."""
    spheres, cylinders = [], []
    if motion is not None and motion.target_distance >= 0:
        spheres.append(
            SpherePrimitive(
                pose=_seen_at(motion.target_distance, motion.target_bearing, 0.03),
                size=Vector3(x=0.015, y=0.015, z=0.015),
                color=color(target_color or "", 0.8),
            )
        )
    if motion is not None and motion.ground_distance >= 0:
        cylinders.append(
            CylinderPrimitive(
                pose=_seen_at(motion.ground_distance, motion.ground_bearing, 0.003),
                size=Vector3(x=0.03, y=0.03, z=0.004),
                bottom_scale=1.0,
                top_scale=1.0,
                color=color(ground_color or "", 0.8),
            )
        )
    return _on_robot(ns, "estimates", spheres=spheres, cylinders=cylinders)
