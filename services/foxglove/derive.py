"""The Foxglove channels derived from the bus: feed every bus message, get Foxglove messages.

Pure (no I/O): the recorder writes the result into its MCAP file, ``nad foxglove`` sends it live.
A malformed bus message is dropped with one log line and counted per key.

Channels: ``foxglove/tf`` (FrameTransform world -> robot from the ground truth, or from the
odometry when there is no simulator; robot -> camera from the camera model), ``foxglove/scene``
(SceneUpdate: arena, bricks, robot, IR rays, the estimated target and ground),
``foxglove/camera_image`` (the frame as foxglove.RawImage: on the bus it is msgpack, which
Foxglove cannot read), ``foxglove/camera_calibration``, ``foxglove/camera_annotations`` (what
vision found, on the image) and ``foxglove/log`` (every service's log lines).
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass
from typing import Any

from foxglove.messages import SceneUpdate

from nad.bus_schemas import MalformedMessage, decode, topic_for_key
from nad.services.foxglove import convert
from nad.services.foxglove.arena_layout import ArenaLayout

PREFIX = "foxglove/"
TF, SCENE, IMAGE, CALIBRATION, ANNOTATIONS, LOG = (
    PREFIX + n
    for n in ("tf", "scene", "camera_image", "camera_calibration", "camera_annotations", "log")
)
TOPICS = (TF, SCENE, IMAGE, CALIBRATION, ANNOTATIONS, LOG)
# Static things are sent again this often (log time), so a viewer that joins or seeks has them.
REPEAT_NS = 1_000_000_000
_DECODED = frozenset(
    {
        "sim/truth",
        "sensors/odometry",
        "sensors/proximity",
        "motion/state",
        "org/behaviors",
        "camera/image",
        "vision/detections",
        "log",
    }
)
log = logging.getLogger("foxglove")


@dataclass(frozen=True)
class Derived:
    """One Foxglove message made from bus traffic, with the topic it goes to and its log time."""

    topic: str
    message: Any  # a foxglove.messages type
    log_time: int


class Deriver:
    """layout: the arena (a simulated run) or None (a real robot: the pose comes from odometry).
    offset_ns: added to every time written (0 = the bus stamps as they are)."""

    def __init__(self, layout: ArenaLayout | None = None, offset_ns: int = 0):
        self.layout, self.offset = layout, offset_ns
        self.malformed: Counter[str] = Counter()
        self.truth_seen = False
        self._prox = self._motion = self._model = None
        self._colors: tuple[str | None, str | None] = (None, None)
        self._last_arena: int | None = None
        self._last_camera: tuple[int, Any] | None = None

    def feed(self, key: str, payload: bytes) -> list[Derived]:
        t = topic_for_key(key)
        if t is None or t.suffix not in _DECODED:
            return []
        try:
            # Any: the suffix picks the handler below, which knows the message's type.
            msg: Any = decode(t.type, payload, key)
        except MalformedMessage as err:
            self.malformed[key] += 1
            log.warning(
                f"dropped malformed message: {err}",
                extra={"fields": {"key": key, "dropped": self.malformed[key]}},
            )
            return []
        return getattr(self, "_on_" + t.suffix.replace("/", "_"))(
            msg, msg.header.stamp + self.offset
        )

    # ---- per topic -------------------------------------------------------------------------------
    def _on_sim_truth(self, msg, ns: int) -> list[Derived]:
        self.truth_seen = True
        r = msg.robot
        sizes = self.layout.brick_sizes if self.layout else {}
        return [
            Derived(TF, convert.robot_transform(ns, r.x, r.y, r.theta), ns),
            self._scene(
                ns,
                convert.brick_entities(ns, msg, sizes)
                + convert.mover_entities(ns, msg, self.layout),
            ),
        ]

    def _on_sensors_odometry(self, msg, ns: int) -> list[Derived]:
        if self.layout is not None or self.truth_seen:
            return []  # the ground truth places the robot
        return [
            Derived(TF, convert.robot_transform(ns, msg.x, msg.y, msg.theta), ns),
            self._scene(ns, []),
        ]

    def _on_sensors_proximity(self, msg, ns: int) -> list[Derived]:
        self._prox = msg
        return []

    def _on_motion_state(self, msg, ns: int) -> list[Derived]:
        self._motion = msg
        return []

    def _on_org_behaviors(self, msg, ns: int) -> list[Derived]:
        self._colors = (msg.target_color, msg.ground_color)
        return []

    def _on_camera_image(self, msg, ns: int) -> list[Derived]:
        self._model = msg.camera
        image = Derived(IMAGE, convert.raw_image(msg), ns)
        shape = (msg.camera, msg.frame_id, msg.width, msg.height)
        if (
            self._last_camera is not None
            and self._last_camera[1] == shape
            and ns - self._last_camera[0] < REPEAT_NS
        ):
            return [image]
        self._last_camera = (ns, shape)
        return [
            image,
            Derived(TF, convert.camera_transform(ns, msg.camera, msg.frame_id), ns),
            Derived(
                CALIBRATION,
                convert.calibration(ns, msg.camera, msg.width, msg.height, msg.frame_id),
                ns,
            ),
        ]

    def _on_vision_detections(self, msg, ns: int) -> list[Derived]:
        if self._model is None:
            return []
        # the image's own timestamp (as in its payload), so the image panel pairs the two
        return [
            Derived(ANNOTATIONS, convert.image_annotations(msg.image_stamp, msg, self._model), ns)
        ]

    def _on_log(self, msg, ns: int) -> list[Derived]:
        return [Derived(LOG, convert.log(ns, msg), ns)]

    # ---- the scene -------------------------------------------------------------------------------
    def _scene(self, ns: int, entities: list) -> Derived:
        entities = [
            *entities,
            convert.robot_entity(ns),
            convert.estimate_entity(ns, self._motion, *self._colors),
        ]
        if self._prox is not None:
            entities.append(convert.ir_entity(ns, self._prox))
        if self.layout is not None and (
            self._last_arena is None or ns - self._last_arena >= REPEAT_NS
        ):
            self._last_arena = ns
            entities.insert(0, convert.arena_entity(ns, self.layout))
        return Derived(SCENE, SceneUpdate(entities=entities), ns)
