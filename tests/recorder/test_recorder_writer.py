"""RecordingWriter: channels, schemas, exact payloads, timestamps, metadata, flushing, bad input."""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.records import Message

import nad.bus_schemas as bus
from nad.services.recorder import LossSummary, RecordingWriter
from nad.services.recorder.channels import raw_image_problems, unwrap, wrap
from nad.services.recorder.scan import ScanResult, scan_records
from tests.recorder.recorder_helpers import (
    CAMERA,
    CLOCK,
    GRIPPER,
    ODOMETRY,
    PROXIMITY,
    TYPES,
    FakeClock,
    camera,
    odometry,
    proximity,
    read_file,
    traffic,
)

META = {"scenario": "fetch_red", "goal": "red->lightgreen", "network_sha256": "ab" * 32}


def write_all(path, messages, **kw) -> LossSummary:
    with RecordingWriter(path, metadata=META, **kw) as w:
        for key, payload, stamp in messages:
            w.write(key, payload, receive_ns=stamp + 1_000)
    return w.close()


def test_one_channel_per_key_with_its_json_schema_and_exact_counts(tmp_path):
    keys = (PROXIMITY, ODOMETRY, GRIPPER, CLOCK, CAMERA)
    written = traffic(40, keys=keys)
    loss = write_all(tmp_path / "run.mcap", written)
    summary, messages, _ = read_file(tmp_path / "run.mcap")

    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == set(keys)
    for key, channel in topics.items():
        schema = summary.schemas[channel.schema_id]
        assert channel.metadata["nad.type"] == bus.schema_name(TYPES[key])
        assert summary.statistics.channel_message_counts[channel.id] == 40
        if key == CAMERA:  # msgpack on the bus: a ros1 message `uint8[] msgpack` around it
            assert (channel.message_encoding, schema.encoding) == ("ros1", "ros1msg")
            assert channel.metadata["nad.wire"] == "msgpack"
            assert schema.name == "nad/CameraImageMsgpack"
            assert schema.data.decode().splitlines()[-1] == "uint8[] msgpack"
            continue
        assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
        assert schema.data == bus.json_schema_bytes(TYPES[key])
        assert schema.name == bus.schema_name(TYPES[key])
    assert summary.statistics.message_count == len(written)
    assert loss.missing == 0 and loss.duplicates == 0 and loss.malformed_total == 0
    assert {(s.key, s.received) for s in loss.streams} == {(k, 40) for k in keys}


def test_payloads_are_stored_byte_for_byte_with_stamp_as_log_time(tmp_path):
    written = traffic(25, keys=(PROXIMITY, CAMERA))
    write_all(tmp_path / "run.mcap", written)
    _, messages, _ = read_file(tmp_path / "run.mcap")
    got = [
        (ch.topic, msg.data, msg.log_time, msg.publish_time, msg.sequence)
        for _, ch, msg in messages
    ]
    expected = [
        (k, wrap(p) if k == CAMERA else p, stamp, stamp + 1_000, i // 2)
        for i, (k, p, stamp) in enumerate(written)
    ]
    assert got == expected  # the camera's msgpack behind its 4-byte length, the rest as it is
    # and every stored payload still decodes as its bus type
    for _, ch, msg in messages:
        bus.decode(TYPES[ch.topic], unwrap(msg.data) if ch.topic == CAMERA else msg.data)


def test_the_wrapper_is_exact_and_refuses_what_is_not_one():
    for payload in (b"", b"\x81\xa1a\x01", bytes(range(256)) * 300):
        assert unwrap(wrap(payload)) == payload and len(wrap(payload)) == len(payload) + 4
    for bad in (b"", b"\x01\x00\x00", wrap(b"abc") + b"x", wrap(b"abc")[:-1]):
        with pytest.raises(ValueError):
            unwrap(bad)


def test_camera_schema_is_a_valid_foxglove_raw_image():
    assert raw_image_problems(bus.json_schema(bus.CameraImage)) == []
    assert bus.CameraImage.FOXGLOVE_SCHEMA == "foxglove.RawImage"
    broken = json.loads(bus.json_schema_bytes(bus.CameraImage))
    broken["properties"]["data"] = {"type": "array"}
    broken["properties"]["width"] = {"type": "number"}
    problems = raw_image_problems(broken)
    assert any("data" in p for p in problems) and any("width" in p for p in problems)
    assert raw_image_problems(bus.json_schema(bus.Odometry))  # not an image at all


def test_unknown_keys_get_schemaless_json_channels(tmp_path):
    path = tmp_path / "run.mcap"
    payload = odometry(0, 5)
    with RecordingWriter(path, metadata=META) as w:
        w.write("nad/khepera/custom/thing", payload, 10)
        w.write("elsewhere/key", payload, 11)
    summary, messages, _ = read_file(path)
    assert {c.topic: c.schema_id for c in summary.channels.values()} == {
        "nad/khepera/custom/thing": 0,
        "elsewhere/key": 0,
    }
    assert all(c.message_encoding == "json" for c in summary.channels.values())
    assert [m.data for _, _, m in messages] == [payload, payload]


def test_schema_shared_by_keys_of_two_robots_is_registered_once(tmp_path):
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata=META) as w:
        w.write("nad/khepera/sensors/proximity", proximity(0, 1), 1)
        w.write("nad/k2/sensors/proximity", proximity(0, 1), 2)
    summary, _, _ = read_file(path)
    assert len(summary.schemas) == 1 and len(summary.channels) == 2
    assert len({c.schema_id for c in summary.channels.values()}) == 1


BAD_PAYLOADS = [
    b"",
    b"not json",
    b"[1,2,3]",
    b'{"header": 5}',
    b'{"no_header": true}',
    b'{"header":{"stamp":-1,"seq":0,"source":"x"}}',
    b'{"header":{"stamp":18446744073709551616,"seq":0,"source":"x"}}',
    b'{"header":{"stamp":1,"seq":-3,"source":"x"}}',
    b'{"header":{"stamp":"1","seq":0,"source":"x"}}',
    b'{"header":{"stamp":1,"seq":0}}',
    b'{"header":{"stamp":1,',
    b"\xff\xfe\x00",
]


def test_malformed_payloads_are_kept_on_their_own_channel_at_the_last_stamp_and_counted(tmp_path):
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata=META) as w:
        assert w.write(PROXIMITY, proximity(0, 50), 60)
        for i, payload in enumerate(BAD_PAYLOADS):
            assert not w.write(PROXIMITY, payload, receive_ns=1000 + i)
        assert w.write(PROXIMITY, proximity(1, 70), 80)
    loss = w.close()
    _, messages, metadata = read_file(path)
    assert [m.data for _, _, m in messages] == [proximity(0, 50), *BAD_PAYLOADS, proximity(1, 70)]
    # Log time stays on the stamps' time base: the newest stamp, never the receive clock.
    assert [m.log_time for _, _, m in messages] == [50, *[50] * len(BAD_PAYLOADS), 70]
    assert [m.publish_time for _, _, m in messages][1:-1] == list(
        range(1000, 1000 + len(BAD_PAYLOADS))
    )
    bad = {ch.topic for _, ch, m in messages if m.data in BAD_PAYLOADS}
    assert bad == {"malformed/" + PROXIMITY}
    (channel,) = {ch.id: ch for _, ch, m in messages if m.data in BAD_PAYLOADS}.values()
    assert channel.schema_id == 0 and channel.metadata["nad.malformed.key"] == PROXIMITY
    assert loss.malformed == {PROXIMITY: len(BAD_PAYLOADS)}
    assert loss.missing == 0 and loss.stream(PROXIMITY, "sim").received == 2
    assert LossSummary.from_metadata(metadata["nad.loss"]) == loss


def test_random_bytes_on_a_typed_key_count_as_malformed_and_keep_the_duration_sane(tmp_path):
    """Random bytes in zenoh's default encoding, before and after a real message: all kept and
    counted, and `nad info`'s duration is that of the stamps (it once printed 1.8e9 s)."""
    import random

    from nad.services.recorder import info

    rng = random.Random(3)
    junk = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40))) for _ in range(200)]
    wall = 1_797_275_439_000_000_000
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata=META, flush_interval_s=None) as w:
        for i, payload in enumerate(junk[:100]):
            w.write(ODOMETRY, payload, wall + i, encoding="zenoh/bytes")
        w.write(ODOMETRY, odometry(0, 2_000_000_000), wall + 500)
        for i, payload in enumerate(junk[100:]):
            w.write(ODOMETRY, payload, wall + 1000 + i, encoding="zenoh/bytes")
        w.write(ODOMETRY, odometry(1, 3_000_000_000), wall + 2000)
    loss = w.close()
    assert loss.malformed == {ODOMETRY: 200}
    summary = info(path)
    assert summary.messages == 202
    assert summary.duration_s == pytest.approx(1.0)
    assert summary.loss.malformed_total == 200
    by_key = {c.key: c.messages for c in summary.channels}
    assert by_key == {ODOMETRY: 2, "malformed/" + ODOMETRY: 200}
    assert "malformed 200" in summary.format()


def test_headerless_messages_before_the_first_stamp_are_written_when_the_file_closes(tmp_path):
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata=META, flush_interval_s=None, time_offset_ns=7) as w:
        w.write(PROXIMITY, b"junk", 123_456)
    assert w.close().malformed == {PROXIMITY: 1}
    _, messages, _ = read_file(path)
    assert [(m.data, m.log_time, m.publish_time) for _, _, m in messages] == [(b"junk", 7, 123_456)]


def test_rebuilt_loss_of_a_truncated_file_counts_the_malformed_channel(tmp_path):
    from nad.services.recorder import info

    path = tmp_path / "run.mcap"
    w = RecordingWriter(path, metadata=META, flush_interval_s=0.0)
    w.write(PROXIMITY, proximity(0, 5), 6)
    w.write(PROXIMITY, b"\x00garbage", 7)
    w.write(PROXIMITY, proximity(1, 8), 9)
    w.flush()  # then "crash": the file is never finished
    truncated = info(path)
    assert truncated.truncated and truncated.loss.rebuilt
    assert truncated.loss.malformed == {PROXIMITY: 1}
    w.close()


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(payloads=st.lists(st.binary(max_size=200), min_size=1, max_size=20))
def test_arbitrary_bytes_never_raise_and_are_all_kept(tmp_path, payloads):
    path = tmp_path / "fuzz.mcap"
    with RecordingWriter(path, metadata=META, overwrite=True) as w:
        for i, payload in enumerate(payloads):
            w.write(ODOMETRY, payload, receive_ns=i)
    loss = w.close()
    _, messages, _ = read_file(path)
    assert [m.data for _, _, m in messages] == payloads
    stamped = sum(s.received for s in loss.streams)
    assert stamped + loss.malformed_total == len(payloads)


def test_bytes_like_payloads_are_accepted(tmp_path):
    path = tmp_path / "run.mcap"
    p = odometry(0, 9)
    with RecordingWriter(path, metadata=META) as w:
        w.write(ODOMETRY, bytearray(p), 1)
        w.write(ODOMETRY, memoryview(odometry(1, 10)), 2)
        with pytest.raises(TypeError, match="bytes-like"):
            w.write(ODOMETRY, 12345, 3)  # type: ignore[arg-type]
    _, messages, _ = read_file(path)
    assert [m.data for _, _, m in messages] == [p, odometry(1, 10)]


def test_non_json_encoding_on_a_typed_key_is_malformed_and_kept_unparsed(tmp_path):
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata=META) as w:
        w.write(PROXIMITY, proximity(0, 6), 7, encoding="application/json")
        w.write(PROXIMITY, b"\x00\x01raw", 5, encoding="text/plain")
    loss = w.close()
    summary, messages, _ = read_file(path)
    channels = {c.topic: c for c in summary.channels.values()}
    raw = channels["malformed/" + PROXIMITY]
    assert raw.schema_id == 0 and raw.metadata["nad.malformed.encoding"] == "text/plain"
    assert channels[PROXIMITY].schema_id != 0 and channels[PROXIMITY].message_encoding == "json"
    assert [m.data for _, _, m in messages] == [proximity(0, 6), b"\x00\x01raw"]
    assert loss.malformed == {PROXIMITY: 1} and loss.stream(PROXIMITY, "sim").received == 1


def test_non_json_encoding_on_a_key_outside_the_registry_is_stored_unparsed_not_malformed(tmp_path):
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata=META) as w:
        w.write("nad/khepera/extra/blob", b"\x00\x01raw", 5, encoding="application/octet-stream")
    loss = w.close()
    summary, messages, _ = read_file(path)
    (channel,) = summary.channels.values()
    assert (channel.topic, channel.message_encoding, channel.schema_id) == (
        "nad/khepera/extra/blob",
        "application/octet-stream",
        0,
    )
    assert loss.malformed_total == 0 and [m.data for _, _, m in messages] == [b"\x00\x01raw"]


def test_run_and_loss_metadata_records(tmp_path):
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata=META) as w:
        for seq in (0, 1, 2, 5, 6):
            w.write(ODOMETRY, odometry(seq, seq * 10), seq * 10)
        w.count_dropped(ODOMETRY, 4)
        w.count_dropped(CAMERA, 0)
    loss = w.close()
    _, _, metadata = read_file(path)
    assert metadata["nad.run"] == META
    assert metadata["nad.loss"]["missing"] == "2"
    assert metadata["nad.loss"]["dropped_queue_total"] == "4"
    assert LossSummary.from_metadata(metadata["nad.loss"]) == loss
    assert loss.lost == 6 and loss.dropped_queue == {ODOMETRY: 4}
    assert "missing 2, dropped 4" in loss.table()


def test_count_dropped_rejects_negative(tmp_path):
    with RecordingWriter(tmp_path / "r.mcap", metadata=META) as w, pytest.raises(ValueError):
        w.count_dropped(ODOMETRY, -1)


def test_flush_interval_puts_messages_on_disk_without_closing(tmp_path):
    clock = FakeClock()
    path = tmp_path / "run.mcap"
    w = RecordingWriter(path, metadata=META, flush_interval_s=0.5, clock=clock)
    try:
        for seq in range(10):
            w.write(ODOMETRY, odometry(seq, seq), seq)
        assert _messages_on_disk(path) == 0  # still in the chunk being built
        clock.advance(0.3)
        w.tick()
        assert _messages_on_disk(path) == 0
        clock.advance(0.3)
        w.tick()
        assert _messages_on_disk(path) == 10
        assert w.stats().flushed_messages == 10
        for seq in range(10, 15):
            w.write(ODOMETRY, odometry(seq, seq), seq)
        clock.advance(0.6)
        w.write(ODOMETRY, odometry(15, 15), 15)  # a write past the interval flushes too
        assert _messages_on_disk(path) == 16
    finally:
        w.close()


def _messages_on_disk(path) -> int:
    with open(path, "rb") as f:
        return sum(isinstance(r, Message) for r in scan_records(f, ScanResult()))


def test_stats_reports_rate_over_the_last_interval(tmp_path):
    clock = FakeClock()
    with RecordingWriter(tmp_path / "r.mcap", metadata=META, clock=clock) as w:
        w.stats()
        for seq in range(50):
            w.write(ODOMETRY, odometry(seq, seq), seq)
        clock.advance(2.0)
        s = w.stats()
        assert s.messages == 50 and s.rate == pytest.approx(25.0)
        assert s.bytes == sum(len(odometry(i, i)) for i in range(50))
        assert s.byte_rate == pytest.approx(s.bytes / 2.0)
        assert s.gaps == 0 and "50 msgs" in s.line()


def test_close_is_idempotent_and_late_writes_are_ignored(tmp_path):
    path = tmp_path / "r.mcap"
    w = RecordingWriter(path, metadata=META)
    w.write(ODOMETRY, odometry(0, 1), 1)
    first = w.close()
    w.write(ODOMETRY, odometry(1, 2), 2)
    assert w.close() is first and w.closed
    summary, _, _ = read_file(path)
    assert summary.statistics.message_count == 1


def test_existing_recording_is_not_overwritten_unless_asked(tmp_path):
    path = tmp_path / "run.mcap"
    write_all(path, traffic(3))
    stale = tmp_path / "run_001.mcap"
    stale.write_bytes(b"old split file")
    with pytest.raises(FileExistsError, match="run.mcap"):
        RecordingWriter(path, metadata=META)
    write_all(path, traffic(2), overwrite=True)
    assert not stale.exists()
    summary, _, _ = read_file(path)
    assert summary.statistics.message_count == 6


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"compression": "gzip"}, "compression 'gzip' not allowed"),
        ({"split_size": 0}, "split_size"),
        ({"split_duration": -1.0}, "split_duration"),
        ({"flush_interval_s": -0.1}, "flush_interval_s"),
    ],
)
def test_bad_options_fail_clearly(tmp_path, kw, match):
    with pytest.raises(ValueError, match=match):
        RecordingWriter(tmp_path / "r.mcap", metadata=META, **kw)


def test_metadata_values_must_be_strings(tmp_path):
    with pytest.raises(TypeError, match="'seed'"):
        RecordingWriter(tmp_path / "r.mcap", metadata={"seed": 3})  # type: ignore[dict-item]


@pytest.mark.parametrize("compression", ["lz4", "none"])
def test_other_compressions_read_back(tmp_path, compression):
    written = traffic(20)
    write_all(tmp_path / "r.mcap", written, compression=compression)
    _, messages, _ = read_file(tmp_path / "r.mcap")
    assert [m.data for _, _, m in messages] == [p for _, p, _ in written]


def test_camera_payload_roundtrips(tmp_path):
    path = tmp_path / "r.mcap"
    frame = camera(3, 1234, width=160, height=120)
    with RecordingWriter(path, metadata=META) as w:
        w.write(CAMERA, frame, 99)
    _, messages, _ = read_file(path)
    ((_, _, msg),) = messages
    image = bus.decode(bus.CameraImage, unwrap(msg.data))
    assert unwrap(msg.data) == frame and msg.log_time == 1234 and len(image.data) == 160 * 120 * 3


def test_json_camera_frames_of_old_recordings_keep_their_foxglove_channel(tmp_path):
    path = tmp_path / "r.mcap"
    binary = camera(0, 1000)
    old = bus.encode_json(bus.decode(bus.CameraImage, camera(1, 2000)))  # a frame as it was sent
    w = RecordingWriter(path, metadata=META)
    assert w.write(CAMERA, binary, 1, "application/msgpack;nad.CameraImage.v1")
    assert w.write(CAMERA, old, 2, "application/json;nad.CameraImage.v1")
    # a payload not in the format its encoding claims is malformed, not misfiled
    assert not w.write(CAMERA, binary, 3, "application/json;nad.CameraImage.v1")
    assert not w.write(CAMERA, old, 4, "application/msgpack;nad.CameraImage.v1")
    loss = w.close()
    summary, messages, _ = read_file(path)
    by_encoding = {
        summary.channels[m.channel_id].message_encoding: m.data
        for _, _, m in messages
        if not summary.channels[m.channel_id].topic.startswith("malformed/")
    }
    assert by_encoding == {"ros1": wrap(binary), "json": old}
    schemas = {
        c.message_encoding: summary.schemas[c.schema_id].name
        for c in summary.channels.values()
        if c.topic == CAMERA
    }
    assert schemas == {"ros1": "nad/CameraImageMsgpack", "json": "foxglove.RawImage"}
    assert (
        bus.decode(bus.CameraImage, old).data == bus.decode(bus.CameraImage, camera(1, 2000)).data
    )
    assert loss.malformed_total == 2 and loss.missing == 0


class _KeyExprLike:
    def __init__(self, text: str):
        self.text = text

    def __str__(self) -> str:
        return self.text


def test_zenoh_style_encodings_and_key_objects_share_one_json_channel(tmp_path):
    path = tmp_path / "r.mcap"
    with RecordingWriter(path, metadata=META) as w:
        w.write(ODOMETRY, odometry(0, 1), 1, encoding="application/json;nad.Odometry.v1")
        w.write(ODOMETRY, odometry(1, 2), 2, encoding="")
        w.write(_KeyExprLike(ODOMETRY), odometry(2, 3), 3)  # type: ignore[arg-type]
        w.write(ODOMETRY, b"\x01", 4, encoding="zenoh/bytes")
    loss = w.close()
    summary, messages, _ = read_file(path)
    assert sorted(c.message_encoding for c in summary.channels.values()) == [
        "application/octet-stream",
        "json",
    ]
    assert {ch.topic for _, ch, _ in messages} == {ODOMETRY, "malformed/" + ODOMETRY}
    assert loss.stream(ODOMETRY, "sim").received == 3 and loss.missing == 0
    assert loss.malformed == {ODOMETRY: 1}


def test_headerless_messages_waiting_for_a_stamp_are_bounded(tmp_path):
    path = tmp_path / "run.mcap"
    with RecordingWriter(path, metadata=META, flush_interval_s=None) as w:
        for i in range(1500):
            w.write(PROXIMITY, b"junk", 10 + i)
        waiting = len(w._pending)
        w.write(PROXIMITY, proximity(0, 5_000), 20_000)
    assert waiting == 500  # the first 1000 went to the file at time_offset_ns
    _, messages, _ = read_file(path)
    times = [m.log_time for _, _, m in messages]
    assert len(messages) == 1501 and times.count(0) == 1000 and times.count(5_000) == 501
