"""Every ROS 2 message the adapter and the export make is, byte for byte, what rosbags' own CDR
serializer makes of the message built by hand from the bus message's fields."""

from __future__ import annotations

import math
from typing import get_args, get_type_hints

import numpy as np
import pytest

from nad.bus_schemas import (
    ActiveBehavior,
    Behaviors,
    CameraImage,
    CameraModel,
    Clock,
    Detection,
    Detections,
    GoalStatus,
    Header,
    LogLine,
    Odometry,
    OrgState,
    Proximity,
    SimTruth,
    Time,
    WheelCommand,
    encode,
    topic_for_key,
)
from nad.bus_schemas.robot import IR_ANGLES_RAD, MAX_WHEEL_SPEED, WHEEL_BASE
from nad.bus_schemas.world import Pose2D
from nad.services.ros2 import topics as T
from nad.services.ros2.core import Converter
from nad.services.ros2.messages import ir_range, wheel_command, wheels_twist
from nad.services.ros2.types import cdr, from_cdr, msgdef, nad_types
from tests.helpers.messages import seen_target
from tests.ros2.stores import own_typestore

NS = 12_345_678_901
H = Header(stamp=NS, seq=3, source="test")
MODEL = CameraModel.from_fov(8, 6, hfov=1.0, vfov=0.8, cam_height=0.06, tilt=0.61, forward=0.02)


@pytest.fixture(scope="module")
def store():
    return own_typestore()


def _mk(store, name, **kw):
    return store.types[name](**kw)


def _stamp(store, ns=NS):
    return _mk(store, "builtin_interfaces/msg/Time", sec=ns // 10**9, nanosec=ns % 10**9)


def _header(store, frame="", ns=NS):
    return _mk(store, "std_msgs/msg/Header", stamp=_stamp(store, ns), frame_id=frame)


def _v3(store, x=0.0, y=0.0, z=0.0):
    return _mk(store, "geometry_msgs/msg/Vector3", x=x, y=y, z=z)


def _only(msgs, topic):
    (m,) = [m for m in msgs if m.topic == topic]
    return m


def _same_bytes(store, made, expected):
    data = cdr(made.msg)
    assert data[:4] == b"\x00\x01\x00\x00"  # CDR little endian encapsulation header
    assert data == bytes(store.serialize_cdr(expected, expected.__msgtype__))
    back = from_cdr(data, expected.__msgtype__)  # and it reads back as its type
    assert type(back).__name__ == type(expected).__name__


def _expect(store, out, topic: str, msgtype: str, **fields) -> None:
    """The message ``out`` has on ``topic`` is, byte for byte, the ``msgtype`` of ``fields``."""
    _same_bytes(store, _only(out, topic), _mk(store, msgtype, **fields))


def _robot_tf(store, x: float, y: float, theta: float):
    """world -> robot at (x, y, theta)."""
    return _mk(
        store,
        "geometry_msgs/msg/TransformStamped",
        header=_header(store, "world"),
        child_frame_id="robot",
        transform=_mk(
            store,
            "geometry_msgs/msg/Transform",
            translation=_v3(store, x, y),
            rotation=_pose(store, 0, 0, theta).orientation,
        ),
    )


def test_camera_image_and_camera_info(store):
    pixels = bytes(range(8 * 6 * 3))
    img = CameraImage(
        header=H,
        timestamp=Time.from_ns(NS),
        frame_id="camera",
        width=8,
        height=6,
        encoding="bgr8",
        step=24,
        data=pixels,
        camera=MODEL,
    )
    out = Converter("khepera").convert(img)
    frame = {"header": _header(store, "camera"), "height": 6, "width": 8}  # both messages'
    _expect(
        store,
        out,
        "/khepera/camera/image_raw",
        "sensor_msgs/msg/Image",
        **frame,
        encoding="bgr8",
        is_bigendian=0,
        step=24,
        data=np.frombuffer(pixels, dtype=np.uint8),
    )
    m = MODEL
    roi = _mk(
        store,
        "sensor_msgs/msg/RegionOfInterest",
        x_offset=0,
        y_offset=0,
        height=0,
        width=0,
        do_rectify=False,
    )
    _expect(
        store,
        out,
        "/khepera/camera/camera_info",
        "sensor_msgs/msg/CameraInfo",
        **frame,
        distortion_model="plumb_bob",
        d=np.zeros(5),
        k=np.array([m.fx, 0, m.cx, 0, m.fy, m.cy, 0, 0, 1.0]),
        r=np.eye(3).ravel(),
        p=np.array([m.fx, 0, m.cx, 0, 0, m.fy, m.cy, 0, 0, 0, 1.0, 0]),
        binning_x=0,
        binning_y=0,
        roi=roi,
    )
    _check_camera_mount(_only(out, T.TF_STATIC).msg, m)


def _check_camera_mount(static, m) -> None:
    """The static transform robot -> camera of camera model ``m``."""
    # robot -> camera: the optical axis (z) looks ahead and down by the tilt, x to the right
    (tf,) = from_cdr(cdr(static), "tf2_msgs/msg/TFMessage").transforms
    assert (tf.header.frame_id, tf.child_frame_id) == ("robot", "camera")
    t = tf.transform.translation
    assert (t.x, t.y, t.z) == pytest.approx((m.forward, 0.0, m.height))
    q = tf.transform.rotation
    assert _rotate((q.x, q.y, q.z, q.w), (0, 0, 1)) == pytest.approx(
        (math.cos(0.61), 0, -math.sin(0.61))
    )
    assert _rotate((q.x, q.y, q.z, q.w), (1, 0, 0)) == pytest.approx((0, -1, 0))


def _rotate(q, v):
    x, y, z, w = q
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    return tuple(r @ np.array(v, dtype=float))


def test_one_range_per_ir_sensor(store):
    values = [1023, 1000, 450, 275, 150, 100, 60, 0]
    out = Converter("khepera").convert(
        Proximity(header=H, values=values, angles=list(IR_ANGLES_RAD))
    )
    expected_m = [
        0.008,
        0.010,
        0.020,
        0.030,
        0.050,
        0.080,
        math.inf,
        math.inf,
    ]  # the calibration's points
    for i, v in enumerate(values):
        made = _only(out, f"/khepera/ir/{i}")
        rng = ir_range(v)
        assert rng == pytest.approx(expected_m[i])
        R = store.types["sensor_msgs/msg/Range"]
        _same_bytes(
            store,
            made,
            R(
                header=_header(store, f"ir_{i}"),
                radiation_type=R.INFRARED,
                field_of_view=0.35,
                min_range=0.008,
                max_range=0.1,
                range=rng,
                variance=0.0,
            ),
        )
    statics = from_cdr(cdr(_only(out, T.TF_STATIC).msg), "tf2_msgs/msg/TFMessage").transforms
    assert [t.child_frame_id for t in statics] == [f"ir_{i}" for i in range(8)]


def _pose(store, x, y, theta):
    return _mk(
        store,
        "geometry_msgs/msg/Pose",
        position=_mk(store, "geometry_msgs/msg/Point", x=x, y=y, z=0.0),
        orientation=_mk(
            store,
            "geometry_msgs/msg/Quaternion",
            x=0.0,
            y=0.0,
            z=math.sin(theta / 2),
            w=math.cos(theta / 2),
        ),
    )


def test_odometry_and_its_tf_without_a_simulator(store):
    odo = Odometry(header=H, left=0.1, right=0.2, x=0.3, y=-0.4, theta=1.2, v=0.05, omega=-0.3)
    out = Converter("khepera", "odometry").convert(odo)
    tw = _mk(store, "geometry_msgs/msg/Twist", linear=_v3(store, 0.05), angular=_v3(store, z=-0.3))
    _expect(
        store,
        out,
        "/khepera/odom",
        "nav_msgs/msg/Odometry",
        header=_header(store, "odom"),
        child_frame_id="robot",
        pose=_mk(
            store,
            "geometry_msgs/msg/PoseWithCovariance",
            pose=_pose(store, 0.3, -0.4, 1.2),
            covariance=np.zeros(36),
        ),
        twist=_mk(
            store, "geometry_msgs/msg/TwistWithCovariance", twist=tw, covariance=np.zeros(36)
        ),
    )
    tf = _robot_tf(store, 0.3, -0.4, 1.2)
    _same_bytes(store, _only(out, T.TF), _mk(store, "tf2_msgs/msg/TFMessage", transforms=[tf]))


def test_ground_truth_places_the_robot_and_the_odometry_frame(store):
    conv = Converter("khepera")
    truth = SimTruth(
        header=H, tick=1, robot=Pose2D(x=0.5, y=0.6, theta=0.7), bricks=[], arm=0.0, opening=1.0
    )
    out = conv.convert(truth)
    tf = _robot_tf(store, 0.5, 0.6, 0.7)
    _same_bytes(store, _only(out, T.TF), _mk(store, "tf2_msgs/msg/TFMessage", transforms=[tf]))
    (odom,) = from_cdr(cdr(_only(out, T.TF_STATIC).msg), "tf2_msgs/msg/TFMessage").transforms
    assert (odom.header.frame_id, odom.child_frame_id) == ("world", "odom")  # the start pose
    assert (odom.transform.translation.x, odom.transform.translation.y) == (0.5, 0.6)
    # once the truth is seen, the odometry no longer places the robot
    later = conv.convert(Odometry(header=H, left=0, right=0, x=9.0, y=9.0, theta=0.0))
    assert [m.topic for m in later] == ["/khepera/odom"]


def test_wheels_and_cmd_vel(store):
    out = Converter("khepera").convert(WheelCommand(header=H, left=0.1, right=0.2))
    _expect(
        store,
        out,
        "/khepera/wheels",
        "geometry_msgs/msg/Twist",
        linear=_v3(store, (0.1 + 0.2) / 2),
        angular=_v3(store, z=(0.2 - 0.1) / WHEEL_BASE),
    )
    twist = wheels_twist(WheelCommand(header=H, left=-0.05, right=0.3))
    back = wheel_command(twist)
    assert (back.left, back.right) == pytest.approx((-0.05, 0.3))
    fast = wheel_command(
        _mk(store, "geometry_msgs/msg/Twist", linear=_v3(store, 3.0), angular=_v3(store, z=2.0))
    )
    assert max(abs(fast.left), abs(fast.right)) == pytest.approx(MAX_WHEEL_SPEED)
    assert (fast.right - fast.left) / ((fast.left + fast.right) / 2) == pytest.approx(
        2.0 * WHEEL_BASE / 3.0
    )
    with pytest.raises(ValueError, match="non-finite"):
        wheel_command(
            _mk(store, "geometry_msgs/msg/Twist", linear=_v3(store, math.nan), angular=_v3(store))
        )


def test_the_networks_org_state(store):
    conv = Converter("khepera")
    state = OrgState(header=H, step=7, u=[0.1, -0.2], m=[1.0, 0.0], network="abc")
    _expect(
        store,
        conv.convert(state),
        "/khepera/org_state",
        "nad_msgs/msg/OrgState",
        header=_header(store),
        step=7,
        u=np.array([0.1, -0.2]),
        m=np.array([1.0, 0.0]),
        network="abc",
    )


def test_the_networks_behaviors(store):
    conv = Converter("khepera")
    beh = Behaviors(
        header=H, step=7, active=[ActiveBehavior(2, "approach object", 0.9)], target_color="green"
    )
    _expect(
        store,
        conv.convert(beh),
        "/khepera/behaviors",
        "nad_msgs/msg/Behaviors",
        header=_header(store),
        step=7,
        active=[
            _mk(
                store,
                "nad_msgs/msg/ActiveBehavior",
                index=2,
                label="approach object",
                activation=0.9,
            )
        ],
        target_color="green",
        ground_color="",
    )


def test_the_networks_goal_status(store):
    conv = Converter("khepera")
    goal = GoalStatus(
        header=H,
        goal="deliver",
        params={"object": "green", "ground": "lightblue"},
        state="reached",
        step=300,
        sources=[4, 5],
        reason="",
    )
    _expect(
        store,
        conv.convert(goal),
        "/khepera/goal_status",
        "nad_msgs/msg/GoalStatus",
        header=_header(store),
        goal="deliver",
        param_names=["object", "ground"],
        param_values=["green", "lightblue"],
        state="reached",
        step=300,
        sources=np.array([4, 5], dtype=np.uint32),
        reason="",
    )


def test_the_networks_detections(store):
    conv = Converter("khepera")
    det = seen_target("green", angle=0.1, distance=0.2, area=0.01, bottom_row=50)
    dets = Detections(header=H, image_stamp=NS - 5, detections=[det], target_color="green")
    _expect(
        store,
        conv.convert(dets),
        "/khepera/detections",
        "nad_msgs/msg/Detections",
        header=_header(store, "camera"),
        image_stamp=_stamp(store, NS - 5),
        detections=[
            _mk(
                store,
                "nad_msgs/msg/Detection",
                color="green",
                kind="object",
                visible=True,
                angle=0.1,
                distance=0.2,
                area=0.01,
                bottom_row=50,
                at_bottom=False,
                ahead=False,
                role="target",
                held=False,
                under=False,
            )
        ],
        target_color="green",
        ground_color="",
    )


def test_the_clock(store):
    conv = Converter("khepera")
    clock = Clock(header=H, tick=4, dt=0.045)
    _same_bytes(
        store,
        _only(conv.convert(clock), T.CLOCK),
        _mk(store, "rosgraph_msgs/msg/Clock", clock=_stamp(store)),
    )


def test_log_lines_go_to_rosout(store):
    line = LogLine(
        header=H, level="warning", name="motion", message="stalled x=1", file="stall.py", line=42
    )
    Log = store.types["rcl_interfaces/msg/Log"]
    _same_bytes(
        store,
        _only(Converter("khepera").convert(line), "/rosout"),
        Log(
            stamp=_stamp(store),
            level=Log.WARN,
            name="motion",
            msg="stalled x=1",
            file="stall.py",
            function="",
            line=42,
        ),
    )


def test_malformed_bus_messages_are_dropped_and_counted():
    seen = []
    conv = Converter("khepera", on_malformed=lambda key, reason: seen.append(key))
    assert conv.feed("nad/khepera/sensors/odometry", b'{"header": 1}') == []
    assert (
        conv.feed(
            "nad/other/sensors/odometry",
            encode(Odometry(header=H, left=0, right=0, x=0, y=0, theta=0)),
        )
        == []
    )
    assert seen == ["nad/khepera/sensors/odometry"]
    default = Converter("khepera")
    default.feed("nad/khepera/org/state", b"not json")
    assert default.malformed == {"nad/khepera/org/state": 1}


def test_topics_and_keys():
    names = T.Names("khepera").all()
    assert T.zenoh_key("/khepera/odom") == "khepera/odom"
    # no ROS 2 topic lands on a bus key, so a mirrored message never poses as one of nad's types
    assert all(topic_for_key(T.zenoh_key(t)) is None for t in names)
    with pytest.raises(KeyError):
        T.Names("khepera").type_of("/khepera/sensors/odometry")
    other = T.Names("khepera", "/lab/bot_1")
    assert (
        other.type_of("/lab/bot_1/odom") == "nav_msgs/msg/Odometry" and other.topic("/tf") == "/tf"
    )
    with pytest.raises(ValueError, match="--namespace '/lab/1bot'"):
        T.Names("khepera", "/lab/1bot")
    with pytest.raises(ValueError, match="the robot name 'k-2'.*--namespace"):
        T.Names("k-2")
    out = Converter("k-2", namespace="/k_2").convert(
        Odometry(header=H, left=0, right=0, x=0, y=0, theta=0)
    )
    assert {m.topic for m in out} == {"/k_2/odom", "/tf", "/tf_static"}


def test_schemas_hold_every_type_they_use():
    assert nad_types() == [
        f"nad_msgs/msg/{n}"
        for n in (
            "ActiveBehavior",
            "Behaviors",
            "Detection",
            "Detections",
            "GoalStatus",
            "OrgState",
        )
    ]
    text = msgdef("nad_msgs/msg/Behaviors")
    assert "MSG: nad_msgs/ActiveBehavior" in text and "MSG: std_msgs/Header" in text


@pytest.mark.parametrize(
    ("ros_type", "bus_type", "renamed"),
    [
        ("nad_msgs/msg/OrgState", OrgState, {}),
        ("nad_msgs/msg/Behaviors", Behaviors, {}),
        ("nad_msgs/msg/ActiveBehavior", ActiveBehavior, {}),
        ("nad_msgs/msg/GoalStatus", GoalStatus, {"params": ("param_names", "param_values")}),
        ("nad_msgs/msg/Detections", Detections, {}),
        ("nad_msgs/msg/Detection", Detection, {}),
    ],
)
def test_the_msg_files_keep_up_with_the_bus_types(store, ros_type, bus_type, renamed):
    """A field added to a bus type without its .msg fails here."""
    ros_fields = [
        f
        for f in store.types[ros_type].__dataclass_fields__
        if f != "__msgtype__" and not f.isupper()
    ]
    bus_fields = [f for f in bus_type.__struct_fields__ if f != "header"]
    expected = [g for f in bus_fields for g in renamed.get(f, (f,))]
    assert sorted(f for f in ros_fields if f != "header") == sorted(expected)


def test_goal_states_are_the_msg_constants(store):
    cls = store.types["nad_msgs/msg/GoalStatus"]
    constants = {getattr(cls, n) for n in dir(cls) if n.startswith("STATE_")}
    assert constants == set(get_args(get_type_hints(GoalStatus)["state"]))
