"""Bus messages -> Foxglove messages: each conversion checked against the official descriptors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from msgspec.structs import replace

from nad.bus_schemas import (
    BrickTruth,
    CameraModel,
    Detection,
    Detections,
    Header,
    LogLine,
    MotionState,
    MoverTruth,
    Odometry,
    Pose2D,
    Proximity,
    SimTruth,
    encode,
)
from nad.bus_schemas import decode as bus_decode
from nad.services.camera.core import camera_image
from nad.services.foxglove import convert
from nad.services.foxglove.arena_layout import layout_from_scenario
from nad.services.foxglove.derive import ANNOTATIONS, CALIBRATION, LOG, SCENE, TF, Deriver
from nad.services.foxglove.geometry import camera_quat, triangulate
from tests.foxglove.proto import decode
from tests.helpers.messages import seen_target

MODEL = CameraModel.from_fov(
    160, 120, hfov=math.radians(60), vfov=math.radians(45), cam_height=0.06, tilt=0.45, forward=0.02
)


def _rotate(q, v):
    x, y, z, w = q
    # v' = q v q*, written out
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    return (
        v[0] + w * tx + y * tz - z * ty,
        v[1] + w * ty + z * tx - x * tz,
        v[2] + w * tz + x * ty - y * tx,
    )


def test_camera_looks_ahead_and_down_by_its_tilt():
    q = camera_quat(0.45)
    view = _rotate(q, (0, 0, 1))
    assert view == pytest.approx((math.cos(0.45), 0, -math.sin(0.45)))
    assert _rotate(q, (1, 0, 0)) == pytest.approx((0, -1, 0))  # image x = the robot's right
    tf = decode("foxglove.FrameTransform", convert.camera_transform(7, MODEL, "camera").encode())
    assert (tf.parent_frame_id, tf.child_frame_id) == ("robot", "camera")
    assert (tf.translation.x, tf.translation.z) == pytest.approx((0.02, 0.06))
    assert tf.timestamp.ToNanoseconds() == 7


def test_robot_transform_and_calibration():
    tf = decode(
        "foxglove.FrameTransform",
        convert.robot_transform(3_000_000_001, 0.2, 0.3, math.pi / 2).encode(),
    )
    assert (tf.parent_frame_id, tf.child_frame_id) == ("world", "robot")
    assert (tf.translation.x, tf.translation.y) == pytest.approx((0.2, 0.3))
    assert (tf.rotation.z, tf.rotation.w) == pytest.approx(
        (math.sin(math.pi / 4), math.cos(math.pi / 4))
    )
    assert (tf.timestamp.seconds, tf.timestamp.nanos) == (3, 1)
    cal = decode(
        "foxglove.CameraCalibration", convert.calibration(0, MODEL, 160, 120, "camera").encode()
    )
    assert list(cal.K) == pytest.approx([MODEL.fx, 0, MODEL.cx, 0, MODEL.fy, MODEL.cy, 0, 0, 1])
    assert (cal.width, cal.height, cal.frame_id) == (160, 120, "camera")


def test_detections_are_annotated_where_vision_found_them():
    dets = Detections(
        header=Header(10, 0, "vision"),
        image_stamp=10,
        detections=[
            seen_target("green", distance=0.3, bottom_row=80),
            Detection(color="red", kind="object", visible=False),
        ],
    )
    ann = decode("foxglove.ImageAnnotations", convert.image_annotations(10, dets, MODEL).encode())
    assert len(ann.circles) == 1 and len(ann.texts) == 1
    assert (ann.circles[0].position.x, ann.circles[0].position.y) == pytest.approx((MODEL.cx, 80))
    assert "green (target)" in ann.texts[0].text


def test_log_levels():
    line = LogLine(
        header=Header(5, 0, "sim"), level="warning", name="sim", message="late", file="f.py", line=3
    )
    log = decode("foxglove.Log", convert.log(5, line).encode())
    assert (log.level, log.name, log.message, log.file, log.line) == (3, "sim", "late", "f.py", 3)


def test_triangles_cover_a_concave_polygon():
    poly = [(0, 0), (2, 0), (2, 2), (1, 1), (0, 2)]
    idx = triangulate(poly)
    assert len(idx) == 9
    area = sum(
        abs(
            (poly[b][0] - poly[a][0]) * (poly[c][1] - poly[a][1])
            - (poly[c][0] - poly[a][0]) * (poly[b][1] - poly[a][1])
        )
        / 2
        for a, b, c in zip(idx[::3], idx[1::3], idx[2::3], strict=True)
    )
    assert area == pytest.approx(3.0)


def _truth(stamp: int, x: float) -> bytes:
    return encode(
        SimTruth(
            header=Header(stamp, stamp, "sim"),
            tick=stamp,
            robot=Pose2D(x, 0.25, 0.1),
            bricks=[BrickTruth(name="green", color="green", pose=Pose2D(0.6, 0.25, 0.0))],
            arm=1.0,
            opening=1.0,
        )
    )


def test_a_simulated_run_places_robot_and_bricks_from_the_truth():
    d = Deriver(layout_from_scenario("task1a"), offset_ns=1000)
    prox = Proximity(
        header=Header(0, 0, "sim"), values=[0, 500, 1023, 0, 0, 0, 0, 0], angles=[0.0] * 8
    )
    motion = MotionState(header=Header(0, 0, "motion"), target_distance=0.3, target_bearing=0.1)
    assert d.feed("nad/khepera/sensors/proximity", encode(prox)) == []
    assert d.feed("nad/khepera/motion/state", encode(motion)) == []
    odo = Odometry(header=Header(0, 0, "sim"), left=0, right=0, x=0, y=0, theta=0)
    assert d.feed("nad/khepera/sensors/odometry", encode(odo)) == []  # the truth places the robot
    out = d.feed("nad/khepera/sim/truth", _truth(0, 0.2))
    assert [o.topic for o in out] == [TF, SCENE] and out[0].log_time == 1000
    scene = decode("foxglove.SceneUpdate", out[1].message.encode())
    ids = [e.id for e in scene.entities]
    assert ids[0] == "arena" and {"brick/green", "robot", "ir", "estimates"} <= set(ids)
    brick = next(e for e in scene.entities if e.id == "brick/green")
    assert (brick.cubes[0].pose.position.x, brick.frame_id) == (pytest.approx(0.6), "world")
    assert len(next(e for e in scene.entities if e.id == "estimates").spheres) == 1
    again = decode(
        "foxglove.SceneUpdate",
        d.feed("nad/khepera/sim/truth", _truth(45, 0.21))[1].message.encode(),
    )
    assert "arena" not in [e.id for e in again.entities]  # static: repeated once a second


def test_a_scripted_mover_is_drawn_where_the_truth_puts_it_in_its_scenario_shape():
    d = Deriver(layout_from_scenario("occluded"))
    truth = replace(
        bus_decode(SimTruth, _truth(0, 0.2)), movers=[MoverTruth(name="occluder", x=0.66, y=0.4)]
    )
    out = d.feed("nad/khepera/sim/truth", encode(truth))
    scene = decode("foxglove.SceneUpdate", out[1].message.encode())
    (mover,) = [e for e in scene.entities if e.id == "mover/occluder"]
    (cube,) = mover.cubes
    assert (cube.pose.position.x, cube.pose.position.y) == (pytest.approx(0.66), pytest.approx(0.4))
    assert (cube.size.y, cube.size.z) == (pytest.approx(0.18), pytest.approx(0.08))


def test_a_real_robot_is_placed_by_odometry_and_bad_input_is_counted():
    d = Deriver(None)
    odo = Odometry(header=Header(5, 0, "bridge"), left=0, right=0, x=0.1, y=0.0, theta=0.0)
    out = d.feed("nad/khepera/sensors/odometry", encode(odo))
    assert [o.topic for o in out] == [TF, SCENE]
    assert decode(
        "foxglove.FrameTransform", out[0].message.encode()
    ).translation.x == pytest.approx(0.1)
    assert d.feed("nad/khepera/sensors/odometry", b'{"header": 1}') == []
    assert d.feed("nad/khepera/sim/truth", b"not json") == []
    assert d.malformed == {"nad/khepera/sensors/odometry": 1, "nad/khepera/sim/truth": 1}
    assert d.feed("somewhere/else", b"x") == [] and d.feed("nad/khepera/cmd/wheels", b"x") == []
    line = LogLine(header=Header(9, 0, "motion"), level="info", name="motion", message="hi")
    assert [o.topic for o in d.feed("nad/khepera/log", encode(line))] == [LOG]
    assert (
        d.feed(
            "nad/khepera/vision/detections",
            encode(Detections(header=Header(9, 0, "vision"), image_stamp=9, detections=[])),
        )
        == []
    )  # no camera model yet
    assert ANNOTATIONS and CALIBRATION


def test_every_camera_frame_becomes_a_raw_image_whether_msgpack_or_old_json():
    from nad.bus_schemas import Header, encode, encode_json
    from nad.services.foxglove.derive import IMAGE

    pixels = (np.arange(160 * 120 * 3) % 251).astype(np.uint8).reshape(120, 160, 3)
    frame = replace(
        camera_image(pixels, 2_000_000_123, MODEL),
        header=Header(stamp=2_000_000_123, seq=0, source="sim"),
    )
    deriver = Deriver()
    for payload in (encode(frame), encode_json(frame)):
        images = [d for d in deriver.feed("nad/khepera/camera/image", payload) if d.topic == IMAGE]
        assert len(images) == 1 and images[0].log_time == 2_000_000_123
        raw = decode("foxglove.RawImage", images[0].message.encode())
        assert (raw.width, raw.height, raw.step, raw.encoding, raw.frame_id) == (
            160,
            120,
            480,
            "bgr8",
            "camera",
        )
        assert (raw.timestamp.seconds, raw.timestamp.nanos) == (2, 123) and raw.data == frame.data
    assert deriver.malformed == {}
    assert deriver.feed("nad/khepera/camera/image", encode(frame)[:-10]) == []  # dropped, counted
    assert deriver.malformed["nad/khepera/camera/image"] == 1
