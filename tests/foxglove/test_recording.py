"""A ``nad run`` recording holds Foxglove's own channels, and its 3D scene is the ground truth."""

from __future__ import annotations

import json
import time
from collections import defaultdict

import foxglove.messages as fm
import pytest
from mcap.reader import make_reader

from nad.bus_schemas import SimTruth, decode
from nad.services.recorder.reader import info
from nad.services.recorder.replay import ReplayOptions, schedule
from tests.foxglove.app_rules import ChannelError, parse_channel
from tests.foxglove.proto import decode as decode_proto
from tests.helpers.runs import EPOCH_1A

OFFICIAL = (
    "FrameTransform",
    "SceneUpdate",
    "RawImage",
    "CameraCalibration",
    "Log",
    "ImageAnnotations",
)


def queue_ahead(runs, items) -> None:
    """The epoch-time run of task 1A queued at the session's start (tests/conftest.py) when a
    selected test reads it."""
    if any("recording" in item.fixturenames for item in items):
        runs.ahead(*EPOCH_1A)


@pytest.fixture(scope="module")
def recording(lockstep_run):
    """The session's epoch-time run of task 1A (tests/ros2/test_export.py exports it) and when it
    started."""
    run = lockstep_run(*EPOCH_1A)
    assert run.proc.returncode == 0, run.proc.stdout[-2000:] + run.proc.stderr[-2000:]
    return run.out / "run.mcap", run.started_ns


def _read(path):
    by_topic = defaultdict(list)
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            by_topic[channel.topic].append((schema, channel, message))
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    return by_topic, meta


def test_foxglove_channels_hold_messages_of_the_official_types(recording):
    path, _ = recording
    by_topic, _ = _read(path)
    seen = {}
    for topic, items in by_topic.items():
        schema, channel, _ = items[0]
        if not topic.startswith("foxglove/"):
            # the camera's msgpack in a ros1 wrapper (the frame itself is on foxglove/camera_image)
            wire = (
                ("ros1msg", "ros1") if topic.endswith("/camera/image") else ("jsonschema", "json")
            )
            assert (schema.encoding, channel.message_encoding) == wire, topic
            continue
        name = schema.name.removeprefix("foxglove.")
        assert schema.encoding == channel.message_encoding == "protobuf"
        assert schema.data == getattr(fm, name).get_schema().data  # the SDK's official definition
        for _, _, m in items:
            decode_proto(schema.name, m.data)
        seen[name] = len(items)
    assert set(OFFICIAL) <= set(seen), seen
    assert all(seen[n] > 0 for n in OFFICIAL)
    levels = {decode_proto("foxglove.Log", m.data).name for _, _, m in by_topic["foxglove/log"]}
    assert {"organization", "sim"} <= levels  # every service's lines


def test_scene_matches_the_ground_truth_at_three_instants(recording):
    path, _ = recording
    by_topic, _ = _read(path)
    truths = [
        (m.log_time, decode(SimTruth, m.data)) for _, _, m in by_topic["nad/khepera/sim/truth"]
    ]
    tfs = {}
    for _, _, m in by_topic["foxglove/tf"]:
        tf = decode_proto("foxglove.FrameTransform", m.data)
        if tf.child_frame_id == "robot":
            tfs[m.log_time] = tf
    scenes = {
        m.log_time: decode_proto("foxglove.SceneUpdate", m.data)
        for _, _, m in by_topic["foxglove/scene"]
    }
    moved = 0.0
    for log_time, truth in (truths[0], truths[len(truths) // 2], truths[-1]):
        tf = tfs[log_time]
        assert (tf.translation.x, tf.translation.y) == pytest.approx(
            (truth.robot.x, truth.robot.y), abs=1e-9
        )
        bricks = {
            e.id: e.cubes[0].pose.position
            for e in scenes[log_time].entities
            if e.id.startswith("brick/")
        }
        assert set(bricks) == {f"brick/{b.name}" for b in truth.bricks}
        for b in truth.bricks:
            p = bricks[f"brick/{b.name}"]
            assert (p.x, p.y) == pytest.approx((b.pose.x, b.pose.y), abs=1e-9)
        moved = max(moved, abs(truth.robot.x - truths[0][1].robot.x))
    assert moved > 0.05  # the instants differ: the robot drove
    green = [b for b in truths[-1][1].bricks if b.color == "green"][0]
    assert green.patch == "lightblue"


def test_epoch_time_shifts_log_times_only_and_recordings_stay_readable(recording):
    path, t0 = recording
    by_topic, meta = _read(path)
    offset = int(meta["nad.run"]["time_offset_ns"])
    assert t0 <= offset <= time.time_ns()
    for _, _, m in by_topic["nad/clock"]:
        assert m.log_time == json.loads(m.data)["header"]["stamp"] + offset
    summary = info(path)
    assert summary.loss.lost == 0
    keys = {s.key for s in schedule(path, ReplayOptions(rate=0))}
    assert keys and not any(
        k.startswith("foxglove/") for k in keys
    )  # derived channels are not replayed


def alerts(path) -> tuple[list[str], dict[str, int]]:
    """The alerts Foxglove and Lichtblick would raise opening ``path`` (their channel parsing and
    JSON-schema conversion), and how many messages of each topic deserialized."""
    problems: list[str] = []
    decoded: dict[str, int] = defaultdict(int)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        readers = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            if channel.schema_id != 0 and schema is None:
                problems.append(f"{channel.topic}: missing schema info")
                continue
            try:
                readers[cid] = parse_channel(channel.message_encoding, schema)
            except ChannelError as err:
                problems.append(f"Error in topic {channel.topic}: {err}")
        for _, channel, message in reader.iter_messages(log_time_order=False):
            if channel.id in readers:
                try:
                    readers[channel.id](message.data)
                    decoded[channel.topic] += 1
                except Exception as err:  # whatever the app's deserializer would throw
                    problems.append(f"{channel.topic} @ {message.log_time}: {err!r}")
    return problems, dict(decoded)


def test_foxglove_and_lichtblick_open_the_recording_without_an_alert(recording):
    path, _ = recording
    problems, decoded = alerts(path)
    assert problems == []
    summary = info(path)
    assert summary.duration_s < 120, summary.format()  # one clock (an --epoch-time run here)
    assert {c.key for c in summary.channels} == set(decoded)  # nad info lists every channel
    for c in summary.channels:
        assert decoded[c.key] == c.messages, c.key  # every message of every channel decodes
    assert {
        "nad/khepera/camera/image",
        "foxglove/camera_image",
        "nad/khepera/org/goal/status",
    } <= set(decoded)


def test_the_rules_catch_what_the_apps_refuse(tmp_path):
    """The checker fails where the apps alert: a msgpack channel, a $ref, an unknown encoding."""
    from mcap.writer import Writer

    path = tmp_path / "bad.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        ref = w.register_schema(
            name="r",
            encoding="jsonschema",
            data=json.dumps(
                {"type": "object", "properties": {"h": {"$ref": "#/$defs/H"}}}
            ).encode(),
        )
        ok = w.register_schema(
            name="ok",
            encoding="jsonschema",
            data=json.dumps(
                {
                    "type": "object",
                    "properties": {"b": {"type": "string", "contentEncoding": "base64"}},
                }
            ).encode(),
        )
        for topic, enc, sid in (
            ("a", "msgpack", 0),
            ("b", "json", ref),
            ("c", "json", ok),
            ("d", "application/octet-stream", 0),
        ):
            ch = w.register_channel(topic=topic, message_encoding=enc, schema_id=sid)
            w.add_message(ch, 1, b'{"b": "AAEC"}' if topic == "c" else b"\x80", 1)
        w.finish()
    problems, decoded = alerts(path)
    assert decoded == {"c": 1}
    assert [p.split(":")[0] for p in problems] == [
        "Error in topic a",
        "Error in topic b",
        "Error in topic d",
    ]
