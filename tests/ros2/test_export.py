"""``nad export ros2``: rosbags (an independent reader) reads the file back, and every message
equals its source message field by field: on the golden task 1A recording (a simulated run with
ground truth) and on a recording made here (no simulator: the pose from the odometry)."""

from __future__ import annotations

import math
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from nad import bus_schemas as bs
from nad.bus_schemas.robot import IR_CALIBRATION_MM, WHEEL_BASE
from nad.services.motion.config import MotionConfig
from nad.services.motion.obstacles import clearance_from_reading
from nad.services.recorder.reader import open_recording
from nad.services.recorder.writer import RecordingWriter
from nad.tools.nad import main as nad_main
from tests.helpers.procs import REPO
from tests.helpers.runs import EPOCH_1A
from tests.recorder import recorder_helpers as rh

GOLDEN = REPO / "tests" / "data" / "task1a.mcap"
NS = "/khepera/"


def _export(src: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "nad.tools.nad", "export", "ros2", str(src), "-o", str(out), *extra],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=120,
    )


def _read_ros(path: Path) -> dict[str, list[tuple[int, object]]]:
    by_topic = defaultdict(list)
    with AnyReader([path]) as reader:
        for conn, log_time, raw in reader.messages():
            by_topic[conn.topic].append((log_time, reader.deserialize(raw, conn.msgtype)))
    return by_topic


def _read_bus(path: Path) -> dict[str, list[tuple[int, object]]]:
    by_suffix = defaultdict(list)
    for rec in open_recording(path, order="log_time"):
        t = bs.topic_for_key(rec.key)
        if t is not None:
            by_suffix[t.suffix].append((rec.log_time, bs.decode(t.type, rec.payload)))
    return by_suffix


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _yaw(q) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def _angle_eq(a: float, b: float) -> bool:
    return abs(math.remainder(a - b, 2 * math.pi)) < 1e-9


def _pairs(ros, bus, topic, suffix):
    r, b = ros[topic], bus[suffix]
    assert len(r) == len(b) > 0, (topic, len(r), len(b))
    for (rt, rm), (bt, bm) in zip(r, b, strict=True):
        assert rt == bt, topic  # the source's log time
        yield rm, bm


def check_against_source(ros, bus, truth: bool) -> None:
    _check_camera(ros, bus)
    _check_sensors(ros, bus)
    _check_log_and_clock(ros, bus)
    _check_frames(ros, bus, truth)


def _check_camera(ros, bus) -> None:
    """Each image and camera info as the camera frame it came from."""
    for rm, bm in _pairs(ros, bus, NS + "camera/image_raw", "camera/image"):
        assert isinstance(bm, bs.CameraImage)
        assert (_ns(rm.header.stamp), rm.header.frame_id) == (bm.header.stamp, bm.frame_id)
        assert (rm.width, rm.height, rm.encoding, rm.step, rm.is_bigendian) == (
            bm.width,
            bm.height,
            bm.encoding,
            bm.step,
            0,
        )
        assert rm.data.tobytes() == bytes(bm.data)
    for rm, bm in _pairs(ros, bus, NS + "camera/camera_info", "camera/image"):
        c = bm.camera
        assert (rm.width, rm.height, rm.header.frame_id) == (bm.width, bm.height, bm.frame_id)
        assert list(rm.k) == [c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1]
        assert list(rm.p) == [c.fx, 0, c.cx, 0, 0, c.fy, c.cy, 0, 0, 0, 1, 0]
        assert rm.distortion_model == "plumb_bob" and not rm.d.any()


def _check_sensors(ros, bus) -> None:
    """Each IR range, odometry and wheel command as the bus message it came from."""
    motion = MotionConfig()
    for i in range(8):
        for rm, bm in _pairs(ros, bus, f"{NS}ir/{i}", "sensors/proximity"):
            assert isinstance(bm, bs.Proximity)
            assert (_ns(rm.header.stamp), rm.header.frame_id, rm.radiation_type) == (
                bm.header.stamp,
                f"ir_{i}",
                1,
            )
            assert rm.min_range == pytest.approx(IR_CALIBRATION_MM[0][0] / 1000, rel=1e-6)
            assert rm.max_range == pytest.approx(IR_CALIBRATION_MM[-1][0] / 1000, rel=1e-6)
            d = clearance_from_reading(bm.values[i], motion)
            assert rm.range == (math.inf if d is None else pytest.approx(d, rel=1e-6))
    for rm, bm in _pairs(ros, bus, NS + "odom", "sensors/odometry"):
        assert isinstance(bm, bs.Odometry)
        p = rm.pose.pose
        assert (_ns(rm.header.stamp), rm.header.frame_id, rm.child_frame_id) == (
            bm.header.stamp,
            "odom",
            "robot",
        )
        assert (p.position.x, p.position.y, p.position.z) == (bm.x, bm.y, 0.0)
        assert _angle_eq(_yaw(p.orientation), bm.theta)
        assert (rm.twist.twist.linear.x, rm.twist.twist.angular.z) == (bm.v, bm.omega)
    if "cmd/wheels" in bus:
        for rm, bm in _pairs(ros, bus, NS + "wheels", "cmd/wheels"):
            assert isinstance(bm, bs.WheelCommand)
            assert rm.linear.x == pytest.approx((bm.left + bm.right) / 2, abs=1e-15)
            assert rm.angular.z == pytest.approx((bm.right - bm.left) / WHEEL_BASE, abs=1e-12)


def _check_log_and_clock(ros, bus) -> None:
    levels = {
        "debug": 10,
        "info": 20,
        "warning": 30,
        "error": 40,
        "critical": 50,
    }  # rcl_interfaces/Log's
    for rm, bm in _pairs(ros, bus, "/rosout", "log"):
        assert isinstance(bm, bs.LogLine)
        assert (_ns(rm.stamp), rm.level, rm.name, rm.msg, rm.file, rm.line) == (
            bm.header.stamp,
            levels[bm.level],
            bm.name,
            bm.message,
            bm.file,
            bm.line,
        )
    for rm, bm in _pairs(ros, bus, "/clock", "clock"):
        assert isinstance(bm, bs.Clock) and _ns(rm.clock) == bm.header.stamp


def _check_frames(ros, bus, truth: bool) -> None:
    """The transforms: world -> robot, and the static ones (odom, camera, IR sensors)."""
    # world -> robot: one per ground truth, or per odometry when there is none
    for rm, bm in _pairs(ros, bus, "/tf", "sim/truth" if truth else "sensors/odometry"):
        (tf,) = rm.transforms
        pose = bm.robot if truth else bm
        assert (tf.header.frame_id, tf.child_frame_id, _ns(tf.header.stamp)) == (
            "world",
            "robot",
            bm.header.stamp,
        )
        assert (tf.transform.translation.x, tf.transform.translation.y) == (pose.x, pose.y)
        assert _angle_eq(_yaw(tf.transform.rotation), pose.theta)
    statics = {t.child_frame_id: t for t in ros["/tf_static"][-1][1].transforms}
    assert {k: t.header.frame_id for k, t in statics.items()} == {
        "odom": "world",
        "camera": "robot",
        **{f"ir_{i}": "robot" for i in range(8)},
    }
    cam = bus["camera/image"][-1][1].camera
    t = statics["camera"].transform.translation
    assert (t.x, t.y, t.z) == (cam.forward, 0.0, cam.height)
    start = bus["sim/truth"][0][1].robot if truth else None
    o = statics["odom"].transform
    assert (o.translation.x, o.translation.y) == ((start.x, start.y) if start else (0.0, 0.0))


def check_network_against_source(ros, bus) -> None:
    for rm, bm in _pairs(ros, bus, NS + "org_state", "org/state"):
        assert isinstance(bm, bs.OrgState)
        assert (_ns(rm.header.stamp), rm.step, rm.network) == (bm.header.stamp, bm.step, bm.network)
        assert rm.u.tolist() == bm.u and rm.m.tolist() == bm.m
    for rm, bm in _pairs(ros, bus, NS + "behaviors", "org/behaviors"):
        assert isinstance(bm, bs.Behaviors)
        assert rm.step == bm.step
        assert [(a.index, a.label, a.activation) for a in rm.active] == [
            (a.index, a.label, a.activation) for a in bm.active
        ]
        assert (rm.target_color, rm.ground_color) == (bm.target_color or "", bm.ground_color or "")
    for rm, bm in _pairs(ros, bus, NS + "goal_status", "org/goal/status"):
        assert isinstance(bm, bs.GoalStatus)
        assert (rm.goal, rm.state, rm.step, rm.reason) == (bm.goal, bm.state, bm.step, bm.reason)
        assert dict(zip(rm.param_names, rm.param_values, strict=True)) == bm.params
        assert rm.sources.tolist() == bm.sources
    for rm, bm in _pairs(ros, bus, NS + "detections", "vision/detections"):
        assert isinstance(bm, bs.Detections)
        assert _ns(rm.image_stamp) == bm.image_stamp and rm.header.frame_id == "camera"
        fields = (
            "color",
            "kind",
            "visible",
            "angle",
            "distance",
            "area",
            "bottom_row",
            "at_bottom",
            "ahead",
            "role",
        )
        assert [tuple(getattr(d, f) for f in fields) for d in rm.detections] == [
            tuple(getattr(d, f) for f in fields) for d in bm.detections
        ]
        assert (rm.target_color, rm.ground_color) == (bm.target_color or "", bm.ground_color or "")


def check_rosbag2_form(path: Path) -> None:
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
    # Foxglove's own ros2msg parser and CDR decoder (mcap_ros2) reads every message too
    decoded: Counter[str] = Counter()
    with open(path, "rb") as f:
        for _, channel, _, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            decoded[channel.topic] += 1
            assert msg is not None
    stats = summary.statistics.channel_message_counts
    assert decoded == Counter({summary.channels[i].topic: n for i, n in stats.items()})


@pytest.fixture(scope="module")
def golden(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "task1a_ros2.mcap"
    r = _export(GOLDEN, out)
    assert r.returncode == 0, r.stderr
    assert "tf from truth" in r.stdout
    return _read_ros(out), _read_bus(GOLDEN), out


def test_golden_run_exports_every_message_equal_to_its_source(golden):
    ros, bus, out = golden
    check_rosbag2_form(out)
    check_against_source(ros, bus, truth=True)
    check_network_against_source(ros, bus)
    assert any(m.state == "reached" for _, m in ros[NS + "goal_status"])
    with AnyReader([out]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types[NS + "camera/image_raw"] == "sensor_msgs/msg/Image"
    assert (
        types[NS + "ir/0"] == "sensor_msgs/msg/Range" and types["/tf"] == "tf2_msgs/msg/TFMessage"
    )
    assert types[NS + "org_state"] == "nad_msgs/msg/OrgState"


def queue_ahead(runs, items) -> None:
    """The epoch-time run of task 1A queued at the session's start (tests/conftest.py) when a
    selected test reads it."""
    if any("fresh" in item.fixturenames for item in items):
        runs.ahead(*EPOCH_1A)


@pytest.fixture(scope="module")
def fresh(lockstep_run, tmp_path_factory):
    """A `nad run` of task 1A made now (epoch log times: the session's, which
    tests/foxglove/test_recording.py reads too), and its export."""
    run = lockstep_run(*EPOCH_1A)
    assert run.proc.returncode == 0, run.proc.stdout[-2000:] + run.proc.stderr[-2000:]
    base = run.out
    out = tmp_path_factory.mktemp("fresh") / "ros2.mcap"
    r = _export(base / "run.mcap", out)
    assert r.returncode == 0, r.stderr
    return _read_ros(out), _read_bus(base / "run.mcap"), out


def test_a_fresh_run_exports_every_message_equal_to_its_source(fresh):
    ros, bus, out = fresh
    check_rosbag2_form(out)
    check_against_source(ros, bus, truth=True)
    check_network_against_source(ros, bus)
    # the recording's epoch log times are kept; the stamps stay on the simulation clock
    ((first_log, first_clock),) = ros["/clock"][:1]
    assert first_log > 10**18 and _ns(first_clock.clock) < 10**12


def _robot_recording(path: Path, **split) -> None:
    """A real-robot-like run: odometry, IR, camera, clock and commands; no ground truth; one
    malformed odometry payload among them."""
    with RecordingWriter(path, metadata={"scenario": "none"}, **split) as w:
        for i in range(20):
            stamp = 1_000_000_000 + i * 45_000_000
            w.write(rh.CLOCK, rh.clock(i, stamp), receive_ns=stamp)
            w.write(rh.PROXIMITY, rh.proximity(i, stamp), receive_ns=stamp)
            w.write(rh.ODOMETRY, rh.odometry(i, stamp), receive_ns=stamp)
            w.write(rh.CAMERA, rh.camera(i, stamp), receive_ns=stamp)
            cmd = bs.WheelCommand(header=rh.header(i, stamp, "motion"), left=0.01 * i, right=0.02)
            w.write("nad/khepera/cmd/wheels", bs.encode(cmd), receive_ns=stamp)
        line = bs.LogLine(
            header=rh.header(0, 1_500_000_000, "bridge"), level="info", name="bridge", message="ok"
        )
        w.write("nad/khepera/log", bs.encode(line), receive_ns=1_500_000_000)
        w.write(
            rh.ODOMETRY,
            b'{"header": {"stamp": 5, "seq": 99, "source": "sim"}, "x": "far"}',
            receive_ns=2 * 10**9,
        )


def test_a_robot_run_without_simulator_takes_the_pose_from_odometry(tmp_path):
    src, out = tmp_path / "robot.mcap", tmp_path / "robot_ros2.mcap"
    _robot_recording(src)
    r = _export(src, out)
    assert r.returncode == 0, r.stderr
    assert "tf from odometry" in r.stdout and "1 malformed source messages dropped" in r.stdout
    ros, bus = _read_ros(out), _read_bus_valid(src)
    check_rosbag2_form(out)
    check_against_source(ros, bus, truth=False)
    assert not {NS + "org_state", NS + "goal_status"} & set(ros)  # nothing invented


def test_a_split_recording_is_exported_whole(tmp_path):
    src, out = tmp_path / "split.mcap", tmp_path / "split_ros2.mcap"
    _robot_recording(src, split_duration=0.3)
    assert (tmp_path / "split_001.mcap").exists()
    r = _export(src, out)
    assert r.returncode == 0, r.stderr
    check_against_source(_read_ros(out), _read_bus_valid(src), truth=False)


def _read_bus_valid(path: Path):
    """The source's messages that decode (the malformed one is not exported)."""
    by_suffix = defaultdict(list)
    for rec in open_recording(path, order="log_time"):
        t = bs.topic_for_key(rec.key)
        try:
            by_suffix[t.suffix].append((rec.log_time, bs.decode(t.type, rec.payload)))
        except ValueError:
            continue
    return by_suffix


def _main(capsys, *args: str) -> tuple[int, str]:
    """`nad export ros2 ...` in this process (no interpreter start per case): exit code, stderr."""
    code = nad_main(["export", "ros2", *args])
    return code, capsys.readouterr().err


def test_usage_errors_name_the_problem(tmp_path, capsys):
    out = tmp_path / "x.mcap"
    out.write_bytes(b"keep")
    code, err = _main(capsys, str(GOLDEN), "-o", str(out))
    assert code == 2 and "exists; pass --force" in err and out.read_bytes() == b"keep"
    code, err = _main(capsys, str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "y.mcap"))
    assert code == 2 and "no such recording" in err
    code, err = _main(capsys, str(GOLDEN), "-o", str(tmp_path / "y.mcap"), "--robot", "other")
    assert code == 2 and "--robot 'other'" in err and "khepera" in err
    code, err = _main(capsys, str(GOLDEN), "-o", str(tmp_path / "y.bag"))
    assert code == 2 and "must end in .mcap" in err
    (tmp_path / "cut.mcap").write_bytes(GOLDEN.read_bytes()[:5000])
    code, err = _main(capsys, str(tmp_path / "cut.mcap"), "-o", str(tmp_path / "y.mcap"))
    assert code == 2 and "cut.mcap" in err and "not a finished MCAP file" in err
    assert not (tmp_path / "y.mcap").exists() and not list(tmp_path.glob("*.partial"))


def test_two_robots_need_robot(tmp_path, capsys):
    src = tmp_path / "two.mcap"
    with RecordingWriter(src, metadata={}) as w:
        for robot in ("khepera", "k2"):
            w.write(f"nad/{robot}/sensors/odometry", rh.odometry(0, 10), receive_ns=10)
    code, err = _main(capsys, str(src), "-o", str(tmp_path / "o.mcap"))
    assert code == 2 and "2 robots (k2, khepera)" in err
    code, err = _main(capsys, str(src), "-o", str(tmp_path / "o.mcap"), "--robot", "k2")
    assert code == 0, err
    ros = _read_ros(tmp_path / "o.mcap")
    assert set(ros) == {"/k2/odom", "/tf_static", "/tf"}
    assert np.isclose(ros["/k2/odom"][0][1].pose.pose.position.x, 0.5)


def test_the_routers_log_is_no_robot(tmp_path, capsys):
    """The router serves no one robot: its log (recorded when it logs after the recorder joined)
    does not make a one-robot run a two-robot recording, and is exported with the robot's."""
    src = tmp_path / "one.mcap"
    line = bs.LogLine(
        header=bs.Header(stamp=5, seq=1, source="router"),
        level="info",
        name="router",
        message="listening",
        file="x.py",
        line=1,
    )
    with RecordingWriter(src, metadata={}) as w:
        w.write(bs.topic("log").key(bs.NO_ROBOT), bs.encode(line), receive_ns=5)
        w.write("nad/khepera/sensors/odometry", rh.odometry(0, 10), receive_ns=10)
    code, err = _main(capsys, str(src), "-o", str(tmp_path / "o.mcap"))
    assert code == 0, err
    ros = _read_ros(tmp_path / "o.mcap")
    assert "/khepera/odom" in ros
    # but its lines are the run's: /rosout carries every process's, as in ROS
    assert [(m.name, m.msg) for _, m in ros["/rosout"]] == [("router", "listening")]
