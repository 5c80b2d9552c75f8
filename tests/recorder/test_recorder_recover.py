"""recover: truncated, corrupt and finished files; the output is always a finished, valid file."""

from __future__ import annotations

import pytest
from mcap.reader import make_reader

from nad.services.recorder import (
    NotMcap,
    RecordingError,
    RecordingWriter,
    info,
    open_recording,
    recover,
)
from nad.services.recorder.channels import bus_payload
from nad.services.recorder.scan import MAGIC
from tests.recorder.recorder_helpers import CAMERA, CLOCK, ODOMETRY, PROXIMITY, traffic

META = {"scenario": "recover"}


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A finished file of many small chunks, and what was written to it."""
    path = tmp_path_factory.mktemp("rec") / "full.mcap"
    written = traffic(600, keys=(PROXIMITY, ODOMETRY, CLOCK, CAMERA))
    with RecordingWriter(path, metadata=META, chunk_size=16_000) as w:
        for key, payload, stamp in written:
            w.write(key, payload, stamp)
    return path, written


def read_back(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [
            (ch.topic, bus_payload(ch, m.data), m.log_time)
            for _, ch, m in reader.iter_messages(log_time_order=False)
        ]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, messages, metadata


def test_finished_file_is_copied_completely_with_its_loss_record(recording, tmp_path):
    src, written = recording
    report = recover(src, tmp_path / "out.mcap")
    assert report.complete and report.messages == len(written) and not report.loss_rebuilt
    summary, messages, metadata = read_back(tmp_path / "out.mcap")
    assert messages == written
    assert metadata["nad.run"] == META and metadata["nad.loss"]["missing"] == "0"
    assert metadata["nad.recover"]["complete"] == "true"
    assert {c.topic for c in summary.channels.values()} == {PROXIMITY, ODOMETRY, CLOCK, CAMERA}


def test_every_truncation_point_recovers_an_intact_prefix(recording, tmp_path):
    src, written = recording
    data = src.read_bytes()
    previous = -1
    cuts = sorted({len(MAGIC), 40, *range(100, len(data), max(1, len(data) // 37)), len(data) - 1})
    for cut in cuts:
        cut_path = tmp_path / f"cut{cut}.mcap"
        cut_path.write_bytes(data[:cut])
        out = tmp_path / f"cut{cut}_recovered.mcap"
        report = recover(cut_path)
        assert report.output == str(out)
        assert report.complete == (cut >= len(data) - len(MAGIC))  # footer intact, magic cut
        summary, messages, metadata = read_back(out)
        assert messages == written[: len(messages)]  # a prefix, byte-exact
        assert len(messages) == report.messages >= previous
        previous = len(messages)
        if messages:
            assert metadata["nad.run"] == META
            assert all(c.schema_id in summary.schemas for c in summary.channels.values())
    assert previous == len(written)  # cut inside the summary: every message survives


def test_corrupt_chunk_is_skipped_and_later_chunks_survive(recording, tmp_path):
    src, written = recording
    data = bytearray(src.read_bytes())
    middle = len(data) // 3
    data[middle : middle + 64] = bytes(64)  # zero part of one chunk's compressed body
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(bytes(data))
    report = recover(broken, tmp_path / "fixed.mcap")
    assert report.corrupt_chunks + report.corrupt_records >= 1
    _, messages, _ = read_back(tmp_path / "fixed.mcap")
    assert 0 < len(messages) < len(written)
    originals = set(written)
    assert all(m in originals for m in messages)
    assert messages[-1] == written[-1]  # chunks after the damage were kept


def test_info_scans_a_truncated_file_and_open_refuses_it(recording, tmp_path):
    src, written = recording
    cut = tmp_path / "half.mcap"
    cut.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
    summary = info(cut)
    assert summary.truncated and 0 < summary.messages < len(written)
    assert summary.loss.rebuilt and summary.loss.missing == 0
    assert "TRUNCATED" in summary.format() and "nad recover" in summary.format()
    with pytest.raises(RecordingError, match="nad recover"):
        open_recording(cut)


def test_refusals_are_clear(recording, tmp_path):
    src, _ = recording
    with pytest.raises(RecordingError, match="overwrite the source"):
        recover(src, src)
    out = tmp_path / "exists.mcap"
    out.write_bytes(b"keep me")
    with pytest.raises(RecordingError, match="already exists"):
        recover(src, out)
    assert out.read_bytes() == b"keep me"
    recover(src, out, overwrite=True)
    assert read_back(out)[0].statistics.message_count > 0
    with pytest.raises(RecordingError, match="no such file"):
        recover(tmp_path / "missing.mcap")


def test_not_an_mcap_file(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello, this is not mcap at all")
    with pytest.raises(NotMcap, match="junk.mcap"):
        recover(junk, tmp_path / "o.mcap")
    assert not (tmp_path / "o.mcap").exists()
    assert not (tmp_path / "o.mcap.partial").exists()
    with pytest.raises(NotMcap, match="junk.mcap"):
        info(junk)


def test_file_cut_inside_the_magic_is_not_mcap(recording, tmp_path):
    src, _ = recording
    stub = tmp_path / "stub.mcap"
    stub.write_bytes(src.read_bytes()[:3])
    with pytest.raises(NotMcap):
        recover(stub, tmp_path / "o.mcap")
