"""Every key expression the system uses, the type it carries and how it is delivered.

Keys are ``nad/<robot>/<suffix>`` (robot = ``khepera`` by default), except the clock,
which is shared by every robot in a simulation: ``nad/clock``. Who publishes and who reads each
key is the dataflow's to say (``nad.services.dataflow``), not the registry's.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import ClassVar, Literal, Protocol

from nad.bus_schemas.codec import payload_wire, wire
from nad.bus_schemas.commands import ArmCommand, GripperCommand, WheelCommand
from nad.bus_schemas.logs import LogLine
from nad.bus_schemas.motion import MotionState
from nad.bus_schemas.neural_fields import NeuralFields
from nad.bus_schemas.organization import Behaviors, GoalReply, GoalRequest, GoalStatus, OrgState
from nad.bus_schemas.perception import Detections
from nad.bus_schemas.robot import CAMERA_MAX_HEIGHT_PX, CAMERA_MAX_WIDTH
from nad.bus_schemas.scene_memory import SceneMemoryState
from nad.bus_schemas.sensors import CameraImage, Clock, GripperState, Odometry, Proximity
from nad.bus_schemas.world import BridgeStatus, SimTruth

DEFAULT_ROBOT = "khepera"
ROOT = "nad"
# A robot name is one key segment: no '/', no wildcards, nothing Zenoh would read specially.
ROBOT_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,31}$"
# The robot segment of a process that serves no one robot (the router's log and liveliness): the
# pattern above never matches it, so no robot can be named so and a reader counts it as no robot.
NO_ROBOT = "-"

# latest: a newer value supersedes an older one; a slow reader may skip values.
# control: every message matters; publishers block rather than drop (CongestionControl.BLOCK).
Delivery = Literal["latest", "control"]

# The largest payload each key's type may have, in bytes: a receiver drops a bigger one before
# decoding it (counted as oversize), so a flood of huge payloads costs no memory or decoding.
# Generous against what the system sends (task 1A, largest seen: proximity 261 B, detections
# 1.2 kB, org state 4.4 kB for the Khepera network), so a bigger arena or network still fits.
KIB = 1024
SMALL = 4 * KIB  # fixed-size readings and commands: a few hundred bytes
MEDIUM = 64 * KIB  # grows with the arena's objects, colours or a goal's text
NETWORK = 1024 * KIB  # ~40 B per neuron: 4.4 kB for the Khepera's 106, room for ~25,000
LOG = 64 * KIB  # one log line, traceback included (the sender cuts its text at LOG_TEXT_MAX)
LOG_TEXT_MAX = (
    8000  # characters of a log line's text on the bus: x6 for JSON escapes still fits LOG
)
# A full-HD bgr8 frame, also as JSON (base64: 4/3 of the pixels, how old recordings hold it),
# with room for its header and camera model.
CAMERA = CAMERA_MAX_WIDTH * CAMERA_MAX_HEIGHT_PX * 3 * 4 // 3 + MEDIUM


class Schematic(Protocol):
    """What every bus type declares: its schema name and revision (``nad.Odometry``, 1)."""

    SCHEMA: ClassVar[str]
    VERSION: ClassVar[int]


# What a key carries: a msgspec Struct class that is also Schematic (no annotation says both at
# once, so it is a bare class here; Topic's annotations use the name because `type` is a field).
BusType = type


@dataclass(frozen=True)
class Topic:
    """One key of the bus: its suffix, the type it carries, how it is delivered and its byte budget."""

    suffix: str
    type: BusType
    delivery: Delivery
    description: str
    max_bytes: int = SMALL  # the largest payload a receiver takes (see SMALL, MEDIUM, ...)
    per_robot: bool = True
    query: bool = False
    reply_type: BusType | None = None
    # Late joiners (a recorder or console started after the publisher): the publisher keeps its
    # last ``history`` messages and answers a query on the key with them (ROS 2's transient-local
    # durability); 0: none kept, a late joiner sees only what comes after it.
    history: int = 0

    def key(self, robot: str = DEFAULT_ROBOT) -> str:
        return f"{ROOT}/{robot}/{self.suffix}" if self.per_robot else f"{ROOT}/{self.suffix}"


def _t(suffix, type_, delivery, description, **kw) -> Topic:
    return Topic(suffix, type_, delivery, description, **kw)


TOPICS: tuple[Topic, ...] = (
    _t(
        "camera/image",
        CameraImage,
        "latest",
        "camera frame with its camera model",
        max_bytes=CAMERA,
    ),
    _t("sensors/proximity", Proximity, "control", "8 IR proximity readings"),
    _t("sensors/odometry", Odometry, "control", "wheel encoders and integrated pose"),
    _t("sensors/gripper", GripperState, "control", "arm position, finger opening, object present"),
    _t("cmd/wheels", WheelCommand, "control", "wheel speeds, m/s"),
    _t("cmd/arm", ArmCommand, "control", "arm position set-point"),
    _t("cmd/gripper", GripperCommand, "control", "open / close the fingers"),
    _t(
        "vision/detections",
        Detections,
        "control",
        "per colour: visible, angle, distance, area",
        max_bytes=MEDIUM,
    ),
    # every camera frame (nad plot draws each step; ~2 kB for three colours at 1 degree, 3.5 % of
    # the 160x120 frames' own bytes); a wide camera at a finer resolution still fits the budget
    _t(
        "vision/fields",
        NeuralFields,
        "latest",
        "selection fields: activation over visual angle per brick colour",
        max_bytes=MEDIUM,
    ),
    _t(
        "org/goal",
        GoalRequest,
        "control",
        "set or cancel a goal (query; reply GoalReply)",
        query=True,
        reply_type=GoalReply,
        max_bytes=MEDIUM,
    ),
    _t(
        "org/goal/status",
        GoalStatus,
        "control",
        "goal history: active, reached, regenerated, failed, cancelled",
        max_bytes=MEDIUM,
        history=16,  # a goal's "active" is published once, maybe before the recorder is up
    ),
    _t("org/state", OrgState, "control", "u and m of every neuron", max_bytes=NETWORK),
    _t(
        "org/behaviors",
        Behaviors,
        "control",
        "active motor neurons and internal variables",
        max_bytes=NETWORK,
    ),
    _t(
        "motion/state",
        MotionState,
        "control",
        "dead-reckoned target/ground estimates, reached flags",
        max_bytes=MEDIUM,
    ),
    _t(
        "motion/memory",
        SceneMemoryState,
        "latest",
        "scene memory: where the camera looked, colours seen",
        max_bytes=MEDIUM,
    ),
    _t("sim/truth", SimTruth, "control", "ground-truth poses, grasp state", max_bytes=MEDIUM),
    _t("bridge/status", BridgeStatus, "control", "serial link health", max_bytes=MEDIUM),
    _t("log", LogLine, "latest", "log lines (level, logger, message)", max_bytes=LOG),
    _t("clock", Clock, "control", "simulation time, one message per control tick", per_robot=False),
)

BY_SUFFIX: dict[str, Topic] = {t.suffix: t for t in TOPICS}
# The largest payload of any key: what a Zenoh session takes in one message at most (its
# transport/link/rx/max_message_size), so a bigger one never even reaches a service.
MAX_MESSAGE_BYTES = max(t.max_bytes for t in TOPICS)


def topic(suffix: str) -> Topic:
    """The registered topic for a key suffix such as ``sensors/proximity``."""
    try:
        return BY_SUFFIX[suffix]
    except KeyError:
        raise KeyError(f"unknown topic {suffix!r}; known: {', '.join(BY_SUFFIX)}") from None


# looked up for every message a reader of all keys takes (the recorder: 3 times), so kept per
# key; bounded, as the keys come from the bus
@functools.lru_cache(maxsize=4096)
def topic_for_key(key: str) -> Topic | None:
    """The topic a concrete key belongs to (``nad/<robot>/<suffix>`` or ``nad/clock``), or None."""
    parts = key.split("/")
    if len(parts) < 2 or parts[0] != ROOT:
        return None
    if len(parts) == 2:
        t = BY_SUFFIX.get(parts[1])
        return t if t is not None and not t.per_robot else None
    t = BY_SUFFIX.get("/".join(parts[2:]))
    return t if t is not None and t.per_robot else None


def robot_of_key(key: str) -> str | None:
    t = topic_for_key(key)
    if t is None or not t.per_robot:
        return None
    robot = key.split("/")[1]
    return None if robot == NO_ROBOT else robot


def with_history() -> tuple[Topic, ...]:
    """The topics whose publishers keep their last messages for late joiners."""
    return tuple(t for t in TOPICS if t.history)


def late_joiner_keys() -> list[str]:
    """What a reader of every key (the recorder) queries, once subscribed, for what it missed:
    each kept topic, of every robot."""
    return [t.key("*") if t.per_robot else t.key() for t in with_history()]


def message_types() -> list[type]:
    """Every type that travels on the bus, requests and replies included."""
    seen: list[type] = []
    for t in TOPICS:
        for ty in (t.type, t.reply_type):
            if ty is not None and ty not in seen:
                seen.append(ty)
    return seen


def schema_name(ty: type[Schematic]) -> str:
    return f"{ty.SCHEMA}.v{ty.VERSION}"


def wire_encoding(ty: type[Schematic], payload: bytes | None = None) -> str:
    """The Zenoh encoding of ``ty`` on the bus (``application/json;nad.Odometry.v1``), or of
    ``payload`` of that type as it is (a recorded JSON camera frame stays JSON on replay)."""
    fmt = wire(ty) if payload is None else payload_wire(payload)
    return f"application/{fmt};{schema_name(ty)}"
