"""Splitting by size and by duration: several standalone files whose union is everything."""

from __future__ import annotations

from nad.services.recorder import RecordingWriter, info, open_recording, recording_files
from nad.services.recorder.channels import bus_payload
from tests.recorder.recorder_helpers import CAMERA, CLOCK, ODOMETRY, PROXIMITY, read_file, traffic

META = {"scenario": "split"}


def record(path, messages, **kw):
    with RecordingWriter(path, metadata=META, **kw) as w:
        for key, payload, stamp in messages:
            w.write(key, payload, stamp + 7)
    return w


def standalone(path):
    """Each file must open on its own, with a schema for every channel it uses."""
    summary, messages, metadata = read_file(path)
    for channel in summary.channels.values():
        assert channel.schema_id in summary.schemas
    assert metadata["nad.run"] == META
    return messages, metadata


def test_split_by_size_gives_valid_files_whose_union_is_everything(tmp_path):
    written = traffic(1500, keys=(PROXIMITY, ODOMETRY, CLOCK, CAMERA))
    base = tmp_path / "run.mcap"
    w = record(base, written, split_size=40_000)
    files = recording_files(base)
    assert files == w.paths and len(files) >= 3
    assert [p.name for p in files[:3]] == ["run.mcap", "run_001.mcap", "run_002.mcap"]
    union = []
    for i, path in enumerate(files):
        messages, metadata = standalone(path)
        assert metadata["nad.segment"]["index"] == str(i)
        nxt = files[i + 1].name if i + 1 < len(files) else ""
        assert metadata["nad.segment"]["next"] == nxt
        union += [(ch.topic, bus_payload(ch, m.data), m.log_time) for _, ch, m in messages]
        if i < len(files) - 1:  # a full file: near the limit, overshooting by at most a chunk
            assert 40_000 <= path.stat().st_size < 40_000 + 15_000
    assert union == written
    assert [(m.key, m.payload) for m in open_recording(base)] == [(k, p) for k, p, _ in written]


def test_split_by_duration_keeps_each_file_within_the_span(tmp_path):
    written = traffic(500, keys=(PROXIMITY, CLOCK), dt_ns=10_000_000)  # 5 s at 100 Hz
    base = tmp_path / "run.mcap"
    record(base, written, split_duration=1.0)
    files = recording_files(base)
    assert len(files) == 5
    union = []
    for path in files:
        messages, _ = standalone(path)
        times = [m.log_time for _, _, m in messages]
        assert max(times) - min(times) < 1_000_000_000
        union += [(ch.topic, bus_payload(ch, m.data), m.log_time) for _, ch, m in messages]
    assert union == written


def test_info_of_a_split_set_adds_up_and_loss_spans_the_boundaries(tmp_path):
    written = [
        m
        for m in traffic(400, keys=(PROXIMITY, ODOMETRY))
        if not (m[0] == PROXIMITY and 190 <= m[2] // 10_000_000 < 210)
    ]  # 20 lost mid-run
    base = tmp_path / "run.mcap"
    w = record(base, written, split_duration=0.5)
    whole = w.close()
    summary = info(base)
    assert len(summary.files) == 8
    assert summary.messages == len(written)
    assert {c.key: c.messages for c in summary.channels} == {PROXIMITY: 380, ODOMETRY: 400}
    assert summary.loss.missing == whole.missing == 20
    assert summary.start_ns == 0 and summary.end_ns == 399 * 10_000_000
    assert info(base, split_set=False).messages < summary.messages


def test_log_time_order_across_a_split_set(tmp_path):
    # two publishers whose stamps interleave out of arrival order
    written = []
    for tick in range(300):
        written.append((PROXIMITY, *traffic(1, (PROXIMITY,), t0_ns=tick * 10_000_000 + 5)[0][1:]))
        written.append((CLOCK, *traffic(1, (CLOCK,), t0_ns=tick * 10_000_000)[0][1:]))
    base = tmp_path / "run.mcap"
    record(base, written, split_size=8_000)
    assert len(recording_files(base)) > 2
    times = [m.log_time for m in open_recording(base, order="log_time")]
    assert times == sorted(t for _, _, t in written)
    file_order = [m.log_time for m in open_recording(base)]
    assert file_order == [t for _, _, t in written] and file_order != times
