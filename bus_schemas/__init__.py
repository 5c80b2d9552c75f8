"""Typed, versioned bus messages and the key expressions they travel on.

Every message starts with a :class:`Header` (stamp ns, seq, source); all quantities are SI
(m, rad, s) or dimensionless fractions. README.md documents every key and field.
"""

from nad.bus_schemas.codec import (
    JSON,
    MSGPACK,
    MalformedMessage,
    decode,
    encode,
    encode_json,
    json_schema,
    json_schema_bytes,
    payload_wire,
    wire,
)
from nad.bus_schemas.commands import ArmCommand, GripperCommand, WheelCommand
from nad.bus_schemas.header import UNSTAMPED, Header, Message
from nad.bus_schemas.logs import LogLine
from nad.bus_schemas.motion import MotionState
from nad.bus_schemas.neural_fields import NeuralField, NeuralFields
from nad.bus_schemas.organization import (
    ActiveBehavior,
    Behaviors,
    GoalReply,
    GoalRequest,
    GoalStatus,
    OrgState,
)
from nad.bus_schemas.perception import Detection, Detections
from nad.bus_schemas.registry import (
    DEFAULT_ROBOT,
    NO_ROBOT,
    TOPICS,
    Topic,
    message_types,
    robot_of_key,
    schema_name,
    topic,
    topic_for_key,
    wire_encoding,
)
from nad.bus_schemas.scene_memory import SceneMemoryState, Sighting
from nad.bus_schemas.sensors import (
    CameraImage,
    CameraModel,
    Clock,
    GripperState,
    Odometry,
    Proximity,
    Time,
)
from nad.bus_schemas.world import BrickTruth, BridgeStatus, MoverTruth, Pose2D, SimTruth

__all__ = [
    "JSON",
    "MSGPACK",
    "DEFAULT_ROBOT",
    "TOPICS",
    "UNSTAMPED",
    "ActiveBehavior",
    "ArmCommand",
    "Behaviors",
    "BridgeStatus",
    "BrickTruth",
    "MoverTruth",
    "CameraImage",
    "CameraModel",
    "Clock",
    "Detection",
    "Detections",
    "GoalReply",
    "GoalRequest",
    "GoalStatus",
    "GripperCommand",
    "GripperState",
    "Header",
    "LogLine",
    "MalformedMessage",
    "Message",
    "MotionState",
    "NeuralField",
    "NeuralFields",
    "Odometry",
    "OrgState",
    "Pose2D",
    "Proximity",
    "SceneMemoryState",
    "Sighting",
    "SimTruth",
    "Time",
    "Topic",
    "WheelCommand",
    "decode",
    "encode",
    "encode_json",
    "json_schema",
    "json_schema_bytes",
    "message_types",
    "payload_wire",
    "NO_ROBOT",
    "robot_of_key",
    "schema_name",
    "topic",
    "topic_for_key",
    "wire",
    "wire_encoding",
]
