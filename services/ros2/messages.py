"""One bus message -> one ROS 2 message (rosbags objects), and cmd_vel -> WheelCommand. Pure.

Each function takes the bus message and the stamp to write (ns); frames as in ``core``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nad.bus_schemas import (
    UNSTAMPED,
    Behaviors,
    CameraImage,
    CameraModel,
    Detections,
    GoalStatus,
    LogLine,
    Odometry,
    OrgState,
    Proximity,
    WheelCommand,
)
from nad.bus_schemas.robot import IR_CALIBRATION_MM, MAX_WHEEL_SPEED, WHEEL_BASE
from nad.services.foxglove import convert
from nad.services.foxglove.geometry import camera_mount, pinhole, yaw_quat
from nad.services.motion.config import MotionConfig
from nad.services.motion.obstacles import clearance_from_reading
from nad.services.ros2.topics import IR_SENSORS
from nad.services.ros2.types import new, typestore, zeroed
from nad.sim.scenario import IRSpec

WORLD, ROBOT, ODOM_FRAME = convert.WORLD, convert.ROBOT, "odom"

# The IR model as a Range: the calibration's nearest and farthest points (a reading saturates
# nearer, and fades into the background farther), the simulated sensor's cone as the field of
# view, and the distance from the reading by motion control's inverse of the calibration curve.
# A reading at or below motion's background floor is "nothing seen": +inf, as REP 117 asks.
IR_MIN_RANGE = IR_CALIBRATION_MM[0][0] / 1000
IR_MAX_RANGE = IR_CALIBRATION_MM[-1][0] / 1000
IR_FIELD_OF_VIEW = IRSpec().cone
_MOTION = MotionConfig()


def ir_range(reading: float) -> float:
    """Distance (m) from an IR sensor of what gives ``reading``, or +inf for background."""
    d = clearance_from_reading(reading, _MOTION)
    return math.inf if d is None else d


# ---- small builders -----------------------------------------------------------------------------


def time(ns: int) -> Any:
    return new("builtin_interfaces/msg/Time", sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(ns: int, frame_id: str = "") -> Any:
    return new("std_msgs/msg/Header", stamp=time(ns), frame_id=frame_id)


def vector3(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
    return new("geometry_msgs/msg/Vector3", x=x, y=y, z=z)


def quaternion(q: tuple[float, float, float, float]) -> Any:
    return new("geometry_msgs/msg/Quaternion", x=q[0], y=q[1], z=q[2], w=q[3])


def twist(v: float, omega: float) -> Any:
    return new("geometry_msgs/msg/Twist", linear=vector3(x=v), angular=vector3(z=omega))


def transform(
    ns: int,
    parent: str,
    child: str,
    xyz: tuple[float, float, float],
    q: tuple[float, float, float, float],
) -> Any:
    tf = new("geometry_msgs/msg/Transform", translation=vector3(*xyz), rotation=quaternion(q))
    return new(
        "geometry_msgs/msg/TransformStamped",
        header=header(ns, parent),
        child_frame_id=child,
        transform=tf,
    )


def robot_transform(ns: int, x: float, y: float, theta: float) -> Any:
    """world -> robot, from the ground truth or the odometry pose (as the Foxglove view has it)."""
    return transform(ns, WORLD, ROBOT, (x, y, 0.0), yaw_quat(theta))


def camera_transform(ns: int, model: CameraModel, frame_id: str) -> Any:
    """robot -> camera optical frame, from the camera model's mounting (as the Foxglove view)."""
    return transform(ns, ROBOT, frame_id, *camera_mount(model.forward, model.height, model.tilt))


def static_transform(ns: int, parent: str, child: str, x: float, y: float, yaw: float) -> Any:
    """A transform in the floor plane: (x, y) and a turn by ``yaw`` about z."""
    return transform(ns, parent, child, (x, y, 0.0), yaw_quat(yaw))


def ir_frame(i: int) -> str:
    return f"ir_{i}"


# ---- one conversion per bus type --------------------------------------------------------------


def wheels_twist(cmd: WheelCommand) -> Any:
    """The command's path speed and turning rate (differential drive on the wheel base)."""
    return twist((cmd.left + cmd.right) / 2, (cmd.right - cmd.left) / WHEEL_BASE)


def wheel_command(tw: Any) -> WheelCommand:
    """cmd_vel -> wheel surface speeds (header unstamped): linear.x and angular.z; the other
    components, which a differential drive cannot follow, are ignored; a wheel speed past
    MAX_WHEEL_SPEED scales both down. Raises ValueError on a non-finite speed."""
    v, omega = float(tw.linear.x), float(tw.angular.z)
    if not (math.isfinite(v) and math.isfinite(omega)):
        raise ValueError(f"non-finite cmd_vel: linear.x={v}, angular.z={omega}")
    half = omega * WHEEL_BASE / 2
    left, right = v - half, v + half
    # beyond the wheels' top speed both are scaled down alike: the curvature asked for is kept
    scale = min(1.0, MAX_WHEEL_SPEED / max(abs(left), abs(right), 1e-12))
    return WheelCommand(header=UNSTAMPED, left=left * scale, right=right * scale)


def image(msg: CameraImage, ns: int) -> Any:
    return new(
        "sensor_msgs/msg/Image",
        header=header(ns, msg.frame_id),
        height=msg.height,
        width=msg.width,
        encoding=msg.encoding,
        is_bigendian=0,
        step=msg.step,
        data=np.frombuffer(bytes(msg.data), dtype=np.uint8),
    )


def camera_info(msg: CameraImage, ns: int) -> Any:
    """The pinhole model (no distortion: the model has none)."""
    c = msg.camera
    k, r, p = pinhole(c.fx, c.fy, c.cx, c.cy)
    return new(
        "sensor_msgs/msg/CameraInfo",
        header=header(ns, msg.frame_id),
        height=msg.height,
        width=msg.width,
        distortion_model="plumb_bob",
        d=np.zeros(5, dtype=np.float64),
        k=np.array(k, dtype=np.float64),
        r=np.array(r, dtype=np.float64),
        p=np.array(p, dtype=np.float64),
        binning_x=0,
        binning_y=0,
        roi=zeroed("sensor_msgs/msg/RegionOfInterest"),  # the whole image
    )


def ranges(msg: Proximity, ns: int) -> list[Any]:
    # rosbags types its message classes as the MsgType base; the constant is on the generated class
    infrared = typestore().types["sensor_msgs/msg/Range"].INFRARED  # type: ignore[attr-defined]
    return [
        new(
            "sensor_msgs/msg/Range",
            header=header(ns, ir_frame(i)),
            radiation_type=infrared,
            field_of_view=IR_FIELD_OF_VIEW,
            min_range=IR_MIN_RANGE,
            max_range=IR_MAX_RANGE,
            range=ir_range(v),
            variance=0.0,
        )
        for i, v in enumerate(msg.values[:IR_SENSORS])
    ]


def odometry(msg: Odometry, ns: int) -> Any:
    pose = new(
        "geometry_msgs/msg/Pose",
        position=new("geometry_msgs/msg/Point", x=msg.x, y=msg.y, z=0.0),
        orientation=quaternion(yaw_quat(msg.theta)),
    )
    zeros = np.zeros(36, dtype=np.float64)  # covariance unknown
    return new(
        "nav_msgs/msg/Odometry",
        header=header(ns, ODOM_FRAME),
        child_frame_id=ROBOT,
        pose=new("geometry_msgs/msg/PoseWithCovariance", pose=pose, covariance=zeros),
        twist=new(
            "geometry_msgs/msg/TwistWithCovariance",
            twist=twist(msg.v, msg.omega),
            covariance=zeros.copy(),
        ),
    )


def org_state(msg: OrgState, ns: int) -> Any:
    return new(
        "nad_msgs/msg/OrgState",
        header=header(ns),
        step=msg.step,
        u=np.array(msg.u, dtype=np.float64),
        m=np.array(msg.m, dtype=np.float64),
        network=msg.network,
    )


def behaviors(msg: Behaviors, ns: int) -> Any:
    active = [
        new("nad_msgs/msg/ActiveBehavior", index=b.index, label=b.label, activation=b.activation)
        for b in msg.active
    ]
    return new(
        "nad_msgs/msg/Behaviors",
        header=header(ns),
        step=msg.step,
        active=active,
        target_color=msg.target_color or "",
        ground_color=msg.ground_color or "",
    )


def goal_status(msg: GoalStatus, ns: int) -> Any:
    return new(
        "nad_msgs/msg/GoalStatus",
        header=header(ns),
        goal=msg.goal,
        param_names=list(msg.params),
        param_values=list(msg.params.values()),
        state=msg.state,
        step=msg.step,
        sources=np.array(msg.sources, dtype=np.uint32),
        reason=msg.reason,
    )


def detections(msg: Detections, ns: int, frame_id: str) -> Any:
    dets = [
        new(
            "nad_msgs/msg/Detection",
            color=d.color,
            kind=d.kind,
            visible=d.visible,
            angle=d.angle,
            distance=d.distance,
            area=d.area,
            bottom_row=d.bottom_row,
            at_bottom=d.at_bottom,
            ahead=d.ahead,
            role=d.role,
            held=d.held,
            under=d.under,
        )
        for d in msg.detections
    ]
    return new(
        "nad_msgs/msg/Detections",
        header=header(ns, frame_id),
        image_stamp=time(msg.image_stamp),
        detections=dets,
        target_color=msg.target_color or "",
        ground_color=msg.ground_color or "",
    )


_ROS_LEVELS = {
    "debug": "DEBUG",
    "info": "INFO",
    "warning": "WARN",
    "error": "ERROR",
    "critical": "FATAL",
}


def log_line(msg: LogLine, ns: int) -> Any:
    """A service's log line as rcl_interfaces/Log (what /rosout carries: rqt_console shows it)."""
    cls = typestore().types["rcl_interfaces/msg/Log"]
    return cls(
        stamp=time(ns),
        level=getattr(cls, _ROS_LEVELS[msg.level]),
        name=msg.name,
        msg=msg.message,
        file=msg.file,
        function="",
        line=msg.line,
    )


def tf_message(transforms: list[Any]) -> Any:
    return new("tf2_msgs/msg/TFMessage", transforms=transforms)
