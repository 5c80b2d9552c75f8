"""The ROS 2 topics nad's data goes out on, their types, and the Zenoh keys that carry them.

A robot's topics live under the namespace ``/<robot>`` (``/khepera/odom``), or another one
given (``--namespace``); their keys are outside ``nad/**``, so the recorder, which takes
``nad/**``, never records the mirror a second time beside nad's own messages; the tf
tree, the clock and the log are the usual global ``/tf``, ``/tf_static``, ``/clock`` and
``/rosout``. No name maps onto a bus key (tests check), so a mirrored message never lands on a
key that carries nad's own type.

Zenoh key of a topic: the topic name without its leading slash, the form zenoh-bridge-ros2dds
routes a ROS 2 topic under by default (``/khepera/odom`` <-> ``khepera/odom``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from nad.bus_schemas.registry import DEFAULT_ROBOT

IMAGE, CAMERA_INFO = "camera/image_raw", "camera/camera_info"
ODOM, WHEELS, CMD_VEL = "odom", "wheels", "cmd_vel"
ORG_STATE, BEHAVIORS, GOAL_STATUS, DETECTIONS = (
    "org_state",
    "behaviors",
    "goal_status",
    "detections",
)
TF, TF_STATIC, CLOCK, ROSOUT = "/tf", "/tf_static", "/clock", "/rosout"
IR_SENSORS = 8


def ir(i: int) -> str:
    """The Range topic of IR sensor ``i`` (0-7, the order of Proximity.values)."""
    return f"ir/{i}"


# relative name -> ROS 2 type, for every topic of a robot (cmd_vel is the one taken in)
ROBOT_TOPICS: dict[str, str] = {
    IMAGE: "sensor_msgs/msg/Image",
    CAMERA_INFO: "sensor_msgs/msg/CameraInfo",
    **{ir(i): "sensor_msgs/msg/Range" for i in range(IR_SENSORS)},
    ODOM: "nav_msgs/msg/Odometry",
    WHEELS: "geometry_msgs/msg/Twist",
    ORG_STATE: "nad_msgs/msg/OrgState",
    BEHAVIORS: "nad_msgs/msg/Behaviors",
    GOAL_STATUS: "nad_msgs/msg/GoalStatus",
    DETECTIONS: "nad_msgs/msg/Detections",
    CMD_VEL: "geometry_msgs/msg/Twist",
}
GLOBAL_TOPICS: dict[str, str] = {
    TF: "tf2_msgs/msg/TFMessage",
    TF_STATIC: "tf2_msgs/msg/TFMessage",
    CLOCK: "rosgraph_msgs/msg/Clock",
    ROSOUT: "rcl_interfaces/msg/Log",
}


# A ROS 2 name: tokens of letters, digits and underscores, none starting with a digit, no "__".
_NAMESPACE = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)+$")


@dataclass(frozen=True)
class Names:
    """A robot's ROS 2 topic names, under ``namespace`` (default ``/<robot>``)."""

    robot: str = DEFAULT_ROBOT
    namespace: str = ""

    def __post_init__(self) -> None:
        given = bool(self.namespace)
        if not given:
            object.__setattr__(self, "namespace", f"/{self.robot}")
        if not _NAMESPACE.match(self.namespace) or "__" in self.namespace:
            what = (
                f"--namespace {self.namespace!r}"
                if given
                else f"the robot name {self.robot!r} (namespace {self.namespace!r})"
            )
            raise ValueError(
                f"{what} is not a ROS 2 name: /a/b of letters, digits and single underscores, "
                f"no token starting with a digit; name one with --namespace"
            )

    def topic(self, name: str) -> str:
        """The full topic name of a robot topic (``odom``) or a global one (``/tf``)."""
        return name if name.startswith("/") else f"{self.namespace}/{name}"

    def all(self) -> dict[str, str]:
        """Every full topic name -> its ROS 2 type."""
        return {**{self.topic(n): t for n, t in ROBOT_TOPICS.items()}, **GLOBAL_TOPICS}

    def type_of(self, topic: str) -> str:
        """The ROS 2 type of a full topic name."""
        try:
            return self.all()[topic]
        except KeyError:
            raise KeyError(f"not a nad ROS 2 topic under {self.namespace}: {topic!r}") from None


def zenoh_key(topic: str) -> str:
    """The Zenoh key zenoh-bridge-ros2dds uses for a ROS 2 topic: the name without its leading '/'."""
    return topic.lstrip("/")
