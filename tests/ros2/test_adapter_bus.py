"""``nad-ros2`` on a bus of the test's own: bus messages come out as CDR under the ROS 2 names
(zenoh-bridge-ros2dds' keys), and a cmd_vel Twist goes in as a WheelCommand on cmd/wheels."""

from __future__ import annotations

import math
import queue
import subprocess
import sys
import time

import numpy as np
import pytest
import zenoh
from rosbags.typesys import Stores, get_typestore

from nad import bus_schemas as bs
from nad.bus_schemas.robot import IR_ANGLES_RAD, WHEEL_BASE
from nad.bus_schemas.world import Pose2D
from nad.services.ros2.topics import CMD_VEL, Names
from nad.services.runtime import Node
from tests.helpers.procs import REPO
from tests.ros2.stores import own_typestore

JAZZY = get_typestore(Stores.ROS2_JAZZY)
T = JAZZY.types


def _twist(v: float, w: float):
    v3 = T["geometry_msgs/msg/Vector3"]
    return T["geometry_msgs/msg/Twist"](linear=v3(x=v, y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=w))


def _until(pred, send, timeout_s: float = 15.0, every_s: float = 0.1):
    """send() until pred() holds: a message is only heard once the routes are up (bounded)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        send()
        got = pred(every_s)
        if got is not None:
            return got
    raise AssertionError("no answer in time")


def _get(q: queue.Queue, timeout_s: float, node: Node | None = None):
    """The next item of ``q``; with ``node``, its typed handlers run (node.poll) meanwhile."""
    if node is not None:
        node.poll(timeout_s)
        timeout_s = 0.0
    try:
        return q.get(timeout=timeout_s) if timeout_s else q.get_nowait()
    except queue.Empty:
        return None


def _odometry_by_hand():
    """nav_msgs/Odometry of x 0.3, y -0.4, theta 1.2, v 0.05, omega -0.3 at 7.000000123 s, built
    with rosbags' own types."""
    msg = T["nav_msgs/msg/Odometry"]
    time_ = T["builtin_interfaces/msg/Time"](sec=7, nanosec=123)
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=0.3, y=-0.4, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(0.6), w=math.cos(0.6)
        ),
    )
    expected = msg(
        header=T["std_msgs/msg/Header"](stamp=time_, frame_id="odom"),
        child_frame_id="robot",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=_twist(0.05, -0.3), covariance=np.zeros(36)
        ),
    )
    return expected


def test_adapter_mirrors_as_cdr_and_turns_cmd_vel_into_wheel_commands(bus, procs):
    procs.service(
        "ros2",
        "--accept-cmd-vel",
        "--pose-from",
        "odometry",
        "--sim-time",
    )
    odom_cdr: queue.Queue = queue.Queue()
    wheels: queue.Queue = queue.Queue()
    with Node("test", bus_log=False) as node:
        node.subscribe_callback(
            "khepera/odom", lambda s: odom_cdr.put((str(s.encoding), s.payload.to_bytes()))
        )
        node.subscribe("cmd/wheels", lambda m, _k: wheels.put(m))
        node.announce()
        assert not node.wait_for(["ros2"], 20), procs.errors("ros2")
        pub = node.publisher("sensors/odometry")
        odo = bs.Odometry(
            header=bs.UNSTAMPED, left=0.1, right=0.2, x=0.3, y=-0.4, theta=1.2, v=0.05, omega=-0.3
        )
        stamp = 7_000_000_123
        encoding, data = _until(lambda t: _get(odom_cdr, t), lambda: pub.publish(odo, stamp))
        assert encoding.startswith("application/cdr")
        # the bytes ROS 2 would send: rosbags' own serialization of the Odometry built by hand
        expected = _odometry_by_hand()
        assert data == bytes(JAZZY.serialize_cdr(expected, "nav_msgs/msg/Odometry"))

        # cmd_vel in: a broken payload is dropped (one log line), a Twist becomes wheel speeds
        node.session.put(
            "khepera/cmd_vel", b"\x00\x01\x00\x00\x01", encoding=zenoh.Encoding.APPLICATION_CDR
        )
        twist = bytes(JAZZY.serialize_cdr(_twist(0.1, 0.5), "geometry_msgs/msg/Twist"))
        clock = node.publisher("clock")

        def send() -> None:  # the tick first: the command is stamped on the simulation's clock
            clock.publish(bs.Clock(header=bs.UNSTAMPED, tick=111, dt=0.045), 4_995_000_000)
            node.session.put("khepera/cmd_vel", twist, encoding=zenoh.Encoding.APPLICATION_CDR)

        seen: list[bs.WheelCommand] = []

        def stamped_on_the_tick(t: float) -> bs.WheelCommand | None:
            node.poll(t)
            while not wheels.empty():
                seen.append(wheels.get())
            return next((c for c in seen if c.header.stamp == 4_995_000_000), None)

        cmd = _until(stamped_on_the_tick, send)
        assert isinstance(cmd, bs.WheelCommand) and cmd.header.source == "ros2"
        # never the wall clock: 0 for a command that came before the adapter heard a tick
        assert {c.header.stamp for c in seen} <= {0, 4_995_000_000}
        assert (cmd.left, cmd.right) == pytest.approx(
            (0.1 - 0.25 * WHEEL_BASE, 0.1 + 0.25 * WHEEL_BASE)
        )
    assert "not a geometry_msgs/Twist" in procs.errors("ros2")


def test_without_accept_cmd_vel_nothing_is_taken_in(bus, procs):
    procs.python("ros2", "-m", "nad.services.ros2")
    wheels_mirror: queue.Queue = queue.Queue()
    wheels: queue.Queue = queue.Queue()
    with Node("test", bus_log=False) as node:
        node.subscribe_callback("khepera/wheels", lambda s: wheels_mirror.put(s.payload.to_bytes()))
        node.subscribe("cmd/wheels", lambda m, _k: wheels.put(m))
        assert not node.wait_for(["ros2"], 20), procs.errors("ros2")
        twist = bytes(JAZZY.serialize_cdr(_twist(0.1, 0.5), "geometry_msgs/msg/Twist"))
        pub = node.publisher("cmd/wheels")
        # a wheel command on the bus is mirrored; by then any cmd_vel sent before it was heard
        node.session.put("khepera/cmd_vel", twist, encoding=zenoh.Encoding.APPLICATION_CDR)
        data = _until(
            lambda t: _get(wheels_mirror, t),
            lambda: pub.publish(bs.WheelCommand(header=bs.UNSTAMPED, left=0.1, right=0.2)),
        )
        got = JAZZY.deserialize_cdr(data, "geometry_msgs/msg/Twist")
        assert got.linear.x == pytest.approx(0.15) and got.angular.z == pytest.approx(
            0.1 / WHEEL_BASE
        )
        node.poll(0.3)
    seen = []
    while not wheels.empty():
        seen.append(wheels.get())
    assert seen and all(m.header.source == "test" for m in seen)  # only our own commands


def test_a_name_ros_2_cannot_take_is_a_usage_error_before_the_bus():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "nad.services.ros2",
            "--robot",
            "k-2",
            "--connect",
            "tcp/127.0.0.1:9",
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert r.returncode == 2 and "the robot name 'k-2'" in r.stderr and "--namespace" in r.stderr


def _one_of_each() -> dict[str, object]:
    """A message of every bus type the adapter mirrors, by key suffix."""
    model = bs.CameraModel.from_fov(4, 2, hfov=1.0, vfov=0.5, cam_height=0.06, tilt=0.6)
    return {
        "camera/image": bs.CameraImage(
            header=bs.UNSTAMPED,
            timestamp=bs.Time.from_ns(5),
            frame_id="camera",
            width=4,
            height=2,
            encoding="bgr8",
            step=12,
            data=bytes(24),
            camera=model,
        ),
        "sensors/proximity": bs.Proximity(
            header=bs.UNSTAMPED, values=[500] * 8, angles=list(IR_ANGLES_RAD)
        ),
        "sensors/odometry": bs.Odometry(
            header=bs.UNSTAMPED, left=0, right=0, x=0.1, y=0.2, theta=0.3
        ),
        "cmd/wheels": bs.WheelCommand(header=bs.UNSTAMPED, left=0.1, right=0.1),
        "org/state": bs.OrgState(header=bs.UNSTAMPED, step=1, u=[0.5], m=[1.0]),
        "org/behaviors": bs.Behaviors(
            header=bs.UNSTAMPED, step=1, active=[bs.ActiveBehavior(0, "approach object", 0.5)]
        ),
        "org/goal/status": bs.GoalStatus(
            header=bs.UNSTAMPED, goal="deliver", params={}, state="active", step=1
        ),
        "vision/detections": bs.Detections(
            header=bs.UNSTAMPED,
            image_stamp=5,
            detections=[bs.Detection(color="green", kind="object", visible=False)],
        ),
        "sim/truth": bs.SimTruth(
            header=bs.UNSTAMPED, tick=1, robot=Pose2D(0.5, 0.5, 0.0), bricks=[], arm=0, opening=1
        ),
        "clock": bs.Clock(header=bs.UNSTAMPED, tick=1, dt=0.045),
        "log": bs.LogLine(header=bs.UNSTAMPED, level="info", name="test", message="hello"),
    }


def test_every_topic_is_mirrored_as_its_type(bus, procs):
    procs.python("ros2", "-m", "nad.services.ros2")
    names = Names("khepera")
    wanted = {t: ty for t, ty in names.all().items() if t != names.topic(CMD_VEL)}
    got: dict[str, bytes] = {}
    with Node("test", bus_log=False) as node:
        for t in wanted:
            node.subscribe_callback(
                t.lstrip("/"), lambda s: got.setdefault("/" + str(s.key_expr), s.payload.to_bytes())
            )
        assert not node.wait_for(["ros2"], 20), procs.errors("ros2")
        pubs = {suffix: node.publisher(suffix) for suffix in _one_of_each()}
        deadline = time.monotonic() + 15
        while set(got) != set(wanted) and time.monotonic() < deadline:
            for suffix, msg in _one_of_each().items():
                pubs[suffix].publish(msg, 1_000)
            time.sleep(0.1)  # bounded resend until the routes are up (not a readiness wait)
    assert set(got) == set(wanted), sorted(set(wanted) - set(got))
    store = own_typestore()
    for topic, data in got.items():  # each one reads back as its type, and is rosbags' CDR of it
        msg = store.deserialize_cdr(data, wanted[topic])
        assert bytes(store.serialize_cdr(msg, wanted[topic])) == data, topic
