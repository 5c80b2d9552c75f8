"""open_recording and info: orders, metadata, foreign files, printable and JSON forms."""

from __future__ import annotations

import json

import pytest
from mcap.writer import Writer

import nad.bus_schemas as bus
from nad.services.recorder import (
    RecordingError,
    RecordingWriter,
    info,
    open_recording,
    recording_files,
)
from nad.services.recorder.reader import dumps
from tests.recorder.recorder_helpers import CAMERA, CLOCK, ODOMETRY, PROXIMITY, odometry, traffic

META = {"scenario": "reader", "goal": "red->lightgreen"}


def record(path, messages):
    with RecordingWriter(path, metadata=META) as w:
        for key, payload, stamp in messages:
            w.write(key, payload, stamp + 3)
    return w.close()


def test_file_order_and_log_time_order(tmp_path):
    # odometry arrives late: its stamps lag the clock by 15 ms
    written = []
    for tick in range(50):
        written.append(traffic(1, (CLOCK,), t0_ns=tick * 10_000_000)[0])
        written.append(traffic(1, (ODOMETRY,), t0_ns=tick * 10_000_000 - 15_000_000 + 10**9)[0])
    path = tmp_path / "r.mcap"
    record(path, written)
    as_stored = list(open_recording(path))
    assert [(m.key, m.payload, m.log_time) for m in as_stored] == written
    assert all(m.publish_time == m.log_time + 3 for m in as_stored)
    assert {m.schema_name for m in as_stored} == {"nad.Clock.v1", "nad.Odometry.v1"}
    by_time = [m.log_time for m in open_recording(path, order="log_time")]
    assert by_time == sorted(t for _, _, t in written)
    with pytest.raises(ValueError, match="order"):
        open_recording(path, order="random")  # type: ignore[arg-type]


def test_info_fields_and_printable_form(tmp_path):
    written = traffic(100, keys=(PROXIMITY, ODOMETRY, CAMERA))
    path = tmp_path / "r.mcap"
    record(path, written)
    summary = info(path)
    assert summary.messages == 300 and not summary.truncated
    assert summary.start_ns == 0 and summary.end_ns == 990_000_000
    assert summary.duration_s == pytest.approx(0.99)
    assert [(c.key, c.type_name, c.messages) for c in summary.channels] == [
        (CAMERA, "nad.CameraImage.v1", 100),
        (ODOMETRY, "nad.Odometry.v1", 100),
        (PROXIMITY, "nad.Proximity.v1", 100),
    ]
    assert summary.metadata["nad.run"] == META
    assert summary.loss.missing == 0 and not summary.loss.rebuilt
    text = summary.format()
    for needle in ("messages:  300", "nad.CameraImage.v1", "scenario=reader", "missing 0"):
        assert needle in text
    as_json = json.loads(dumps(summary))
    assert as_json["messages"] == 300 and as_json["loss"]["missing"] == 0
    # the camera frame's wire form (msgpack), recorded inside a ros1 message the apps decode
    assert as_json["channels"][0]["schema_name"] == "nad/CameraImageMsgpack"
    assert as_json["channels"][0]["type_name"] == "nad.CameraImage.v1"
    assert as_json["channels"][0]["message_encoding"] == "msgpack"


def test_info_of_a_foreign_file_counts_gaps_from_the_headers(tmp_path):
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("Odometry", "jsonschema", bus.json_schema_bytes(bus.Odometry))
        ch = w.register_channel(ODOMETRY, "json", sid)
        raw = w.register_channel("raw/bytes", "cdr", 0)
        for seq in (0, 1, 2, 6, 7):
            w.add_message(ch, seq, odometry(seq, seq), seq)
        w.add_message(raw, 9, b"\x00\x01", 9)
        w.finish()
    summary = info(path)
    assert summary.messages == 6 and summary.loss.rebuilt
    assert summary.loss.missing == 3 and summary.loss.malformed_total == 0
    assert "nad.run" not in summary.metadata


def test_recording_paths(tmp_path):
    with pytest.raises(RecordingError, match="no such recording"):
        recording_files(tmp_path / "nope.mcap")
    with pytest.raises(RecordingError, match="no .mcap files"):
        recording_files(tmp_path)
    record(tmp_path / "a.mcap", traffic(3))
    record(tmp_path / "b.mcap", traffic(4))
    assert [p.name for p in recording_files(tmp_path)] == ["a.mcap", "b.mcap"]
    assert info(tmp_path).messages == 21
    assert len(list(open_recording(tmp_path))) == 21


def test_files_shorter_than_the_magic_are_a_recording_error(tmp_path):
    from nad.services.recorder.errors import RecordingError
    from nad.services.recorder.reader import info as read_info
    from nad.services.recorder.reader import open_recording as read_all

    for content in (b"", b"ab", b"\x89MCAP"):
        path = tmp_path / "tiny.mcap"
        path.write_bytes(content)
        with pytest.raises(RecordingError):
            read_info(path)
        with pytest.raises(RecordingError):
            list(read_all(path))
