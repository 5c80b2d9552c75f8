"""The stream of bus messages -> ROS 2 messages. Pure: no I/O.

Feed every bus message (key, payload) to :class:`Converter`; it returns the ROS 2 messages it
makes (rosbags objects, one per type built in :mod:`messages`; :func:`types.cdr` gives their
bytes) and keeps the state between messages: the static transforms, where the pose comes from,
the camera's frame. A malformed bus message is dropped with one log line and counted per key.

Frames (the Foxglove view's, with its transforms' geometry): ``world`` (the arena; for a
robot without a simulator, where its odometry started), ``robot`` (x forward, y left, z up, on the
floor), the camera's optical frame (the image's ``frame_id``), ``odom`` (the odometry frame: the
robot's start pose) and ``ir_<i>`` (IR sensor i on the body's rim, x along its axis).
``/tf`` carries world -> robot (from the ground truth, or from the odometry when there is none);
``/tf_static`` carries world -> odom, robot -> camera and robot -> ir_<i>, each message holding
all of them, sent again when one changes and at least every REPEAT_NS.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from nad.bus_schemas import (
    NO_ROBOT,
    Behaviors,
    CameraImage,
    Clock,
    Detections,
    GoalStatus,
    LogLine,
    MalformedMessage,
    Odometry,
    OrgState,
    Proximity,
    SimTruth,
    WheelCommand,
    decode,
    topic_for_key,
)
from nad.bus_schemas.robot import BODY_RADIUS
from nad.services.dataflow import role
from nad.services.foxglove.derive import REPEAT_NS
from nad.services.ros2 import messages as M
from nad.services.ros2 import topics as T
from nad.services.ros2.messages import ODOM_FRAME, ROBOT, WORLD
from nad.services.ros2.settings import PoseSource
from nad.services.ros2.types import new
from nad.sim.ir import MOUNT_DEG

log = logging.getLogger("ros2")


@dataclass(frozen=True)
class RosMessage:
    """One ROS 2 message made from bus traffic, with its topic and header stamp."""

    topic: str  # full ROS 2 topic name
    msg: Any  # a rosbags message object
    stamp_ns: int  # its header stamp (or the bus stamp of a header-less type)

    @property
    def typename(self) -> str:
        return self.msg.__msgtype__


# ---- the stream ---------------------------------------------------------------------------------

# the bus topics that have a ROS 2 form
FED = frozenset(role("ros2").reads)  # what the dataflow declares the adapter reads


class Converter:
    """One robot's bus messages -> ROS 2 messages.

    pose_source: where world -> robot comes from: ``truth`` (sim/truth), ``odometry``, or ``auto``
    (the odometry until a ground truth is seen, then the truth only). on_malformed(key, reason):
    told of each malformed bus message (a node counts it with its other drops); by default it is
    counted in ``malformed`` and logged here. namespace: of the robot's topics (default /<robot>)."""

    def __init__(
        self,
        robot: str,
        pose_source: PoseSource = "auto",
        on_malformed: Callable[[str, str], None] | None = None,
        namespace: str = "",
    ):
        if pose_source not in ("auto", "truth", "odometry"):
            raise ValueError(f"pose_source must be auto, truth or odometry, got {pose_source!r}")
        self.names = T.Names(robot, namespace)  # ValueError: not a ROS 2 namespace
        self.robot, self.pose_source = robot, pose_source
        self.malformed: Counter[str] = Counter()
        self._on_malformed = on_malformed or self._count_malformed
        self.truth_seen = False
        self._statics: dict[str, Any] = {}  # child frame -> TransformStamped
        self._static_sent: int | None = None
        self._static_changed = False
        self._camera_shape: tuple[Any, str] | None = None
        self._camera_frame = "camera"
        self._own = {self.robot, NO_ROBOT}  # the robot segments whose keys this converter takes

    def feed(self, key: str, payload: bytes) -> list[RosMessage]:
        t = topic_for_key(key)
        # a robot's topic of this robot, or of no robot (the router's log: /rosout holds every
        # process's lines, as ROS's does)
        if t is None or t.suffix not in FED or (t.per_robot and key.split("/")[1] not in self._own):
            return []
        try:
            msg: Any = decode(
                t.type, payload, key
            )  # Any: FED's converter for the suffix knows its type
        except MalformedMessage as err:
            self._on_malformed(key, str(err))
            return []
        return self.convert(msg)

    def _count_malformed(self, key: str, reason: str) -> None:
        self.malformed[key] += 1
        log.warning(
            f"dropped malformed message: {reason}",
            extra={"fields": {"key": key, "dropped": self.malformed[key]}},
        )

    def convert(self, msg: Any) -> list[RosMessage]:
        """The ROS 2 messages of one decoded bus message (any type: others give none)."""
        ns = msg.header.stamp
        out = self._convert(msg, ns)
        if self._statics and (
            self._static_changed or self._static_sent is None or ns - self._static_sent >= REPEAT_NS
        ):
            self._static_changed, self._static_sent = False, ns
            out.append(RosMessage(T.TF_STATIC, M.tf_message(list(self._statics.values())), ns))
        return out

    def _set_static(self, child: str, tf: Any) -> None:
        old = self._statics.get(child)
        if (
            old is None
            or old.transform != tf.transform
            or old.header.frame_id != tf.header.frame_id
        ):
            self._statics[child] = tf
            self._static_changed = True

    def _on(self, name: str, msg: Any, ns: int) -> RosMessage:
        return RosMessage(self.names.topic(name), msg, ns)

    def _convert(self, msg: Any, ns: int) -> list[RosMessage]:
        if isinstance(msg, CameraImage):
            return self._camera(msg, ns)
        if isinstance(msg, Proximity):
            return self._proximity(msg, ns)
        if isinstance(msg, Odometry):
            return self._odometry(msg, ns)
        if isinstance(msg, SimTruth):
            return self._truth(msg, ns)
        if isinstance(msg, WheelCommand):
            return [self._on(T.WHEELS, M.wheels_twist(msg), ns)]
        if isinstance(msg, OrgState):
            return [self._on(T.ORG_STATE, M.org_state(msg, ns), ns)]
        if isinstance(msg, Behaviors):
            return [self._on(T.BEHAVIORS, M.behaviors(msg, ns), ns)]
        if isinstance(msg, GoalStatus):
            return [self._on(T.GOAL_STATUS, M.goal_status(msg, ns), ns)]
        if isinstance(msg, Detections):
            return [self._on(T.DETECTIONS, M.detections(msg, ns, self._camera_frame), ns)]
        if isinstance(msg, LogLine):
            return [RosMessage(T.ROSOUT, M.log_line(msg, ns), ns)]
        if isinstance(msg, Clock):
            return [RosMessage(T.CLOCK, new("rosgraph_msgs/msg/Clock", clock=M.time(ns)), ns)]
        return []

    def _camera(self, msg: CameraImage, ns: int) -> list[RosMessage]:
        """The image and its camera info; the camera's mount on a new camera or frame."""
        self._camera_frame = msg.frame_id
        if self._camera_shape != (msg.camera, msg.frame_id):
            self._camera_shape = (msg.camera, msg.frame_id)
            self._set_static(msg.frame_id, M.camera_transform(ns, msg.camera, msg.frame_id))
        return [
            self._on(T.IMAGE, M.image(msg, ns), ns),
            self._on(T.CAMERA_INFO, M.camera_info(msg, ns), ns),
        ]

    def _proximity(self, msg: Proximity, ns: int) -> list[RosMessage]:
        """A range per IR sensor, each sensor's mount as a static transform."""
        for i, angle in enumerate(msg.angles[: T.IR_SENSORS]):
            m, frame = math.radians(MOUNT_DEG[i]), M.ir_frame(i)
            self._set_static(
                frame,
                M.static_transform(
                    ns, ROBOT, frame, BODY_RADIUS * math.cos(m), BODY_RADIUS * math.sin(m), angle
                ),
            )
        return [self._on(T.ir(i), r, ns) for i, r in enumerate(M.ranges(msg, ns))]

    def _odometry(self, msg: Odometry, ns: int) -> list[RosMessage]:
        """The odometry, and the robot's pose from it when it is the pose source."""
        out = [self._on(T.ODOM, M.odometry(msg, ns), ns)]
        if self.pose_source == "odometry" or (self.pose_source == "auto" and not self.truth_seen):
            if (
                ODOM_FRAME not in self._statics
            ):  # no ground truth: the world is where odometry began
                self._set_static(ODOM_FRAME, M.static_transform(ns, WORLD, ODOM_FRAME, 0, 0, 0))
            out.append(
                RosMessage(T.TF, M.tf_message([M.robot_transform(ns, msg.x, msg.y, msg.theta)]), ns)
            )
        return out

    def _truth(self, msg: SimTruth, ns: int) -> list[RosMessage]:
        """The robot's pose from the ground truth (when it is the pose source)."""
        if self.pose_source == "odometry":
            return []
        r = msg.robot
        if not self.truth_seen:  # the odometry frame is the robot's start pose
            self._set_static(
                ODOM_FRAME, M.static_transform(ns, WORLD, ODOM_FRAME, r.x, r.y, r.theta)
            )
        self.truth_seen = True
        return [RosMessage(T.TF, M.tf_message([M.robot_transform(ns, r.x, r.y, r.theta)]), ns)]
