"""The ROS 2 adapter's options (``nad-ros2``), and the one ``--namespace`` that ``nad export ros2``
takes as well; light to import (no rosbags, no zenoh), as ``nad --help`` imports the CLI."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

from nad.bus_schemas.registry import DEFAULT_ROBOT
from nad.services.ros2 import topics as T
from nad.services.runtime.option_fields import option

PoseSource = Literal["auto", "truth", "odometry"]  # where /tf's world -> robot comes from


@dataclass(frozen=True)
class Ros2Settings:
    """The ROS 2 service's checked options: whether cmd_vel is taken in, the topics' namespace,
    where the pose comes from; each field but ``robot`` is its option (``nad-ros2 --help``)."""

    accept_cmd_vel: bool = field(
        default=False,
        metadata=option(
            "take geometry_msgs/Twist on /<robot>/cmd_vel in as wheel commands "
            "(cmd/wheels); off by default, so a ROS 2 graph only watches"
        ),
    )
    namespace: str = field(
        default="",
        metadata=option("ROS 2 namespace of the robot's topics (default /ROBOT)", metavar="NS"),
    )
    pose_from: PoseSource = field(
        default="auto",
        metadata=option(
            "where /tf's world -> robot comes from: the simulator's ground truth, "
            "the odometry, or auto (odometry until a ground truth is seen; default)",
            choices=get_args(PoseSource),
        ),
    )
    robot: str = DEFAULT_ROBOT  # the bus option's (--robot)

    def __post_init__(self) -> None:
        T.Names(self.robot, self.namespace)  # a bad namespace: a ValueError naming --namespace

    @property
    def names(self) -> T.Names:
        """The robot's topic names."""
        return T.Names(self.robot, self.namespace)
