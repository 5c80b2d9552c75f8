"""A recorder SIGKILLed mid-run loses at most the last flush interval, and recover gets the rest."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

from nad.services.recorder import RecordingError, info, open_recording, recover
from tests.recorder.recorder_helpers import ODOMETRY, odometry

# The child records a deterministic stream (payload = odometry(seq, seq * 1 ms)) and reports, after
# every change, how many messages its last flush had handed to the OS.
CHILD = """
import sys, time
from nad.services.recorder import RecordingWriter
from tests.recorder.recorder_helpers import ODOMETRY, odometry
path, report = sys.argv[1], sys.argv[2]
w = RecordingWriter(path, metadata={"scenario": "sigkill"}, flush_interval_s=0.2)
reported = -1
with open(report, "w", buffering=1) as out:
    seq = 0
    while True:
        w.write(ODOMETRY, odometry(seq, seq * 1_000_000), time.time_ns())
        seq += 1
        if seq % 20 == 0:
            flushed = w.stats().flushed_messages
            if flushed != reported:
                out.write(f"{flushed}\\n")
                reported = flushed
            time.sleep(0.001)  # share the two cores with the test
"""


REPO = Path(__file__).resolve().parents[2]


def last_report(report) -> int:
    lines = report.read_text().split()
    return int(lines[-1]) if lines else -1


def test_sigkill_loses_at_most_the_last_flush_interval(tmp_path):
    path, report = tmp_path / "killed.mcap", tmp_path / "report.txt"
    report.write_text("")
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path), str(report)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=REPO,
    )
    try:
        deadline = time.monotonic() + 30
        while last_report(report) < 2000 or len(report.read_text().split()) < 4:
            assert child.poll() is None, child.stderr.read().decode()
            assert time.monotonic() < deadline, "child never flushed enough"
            time.sleep(0.05)
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
        child.wait(timeout=10)
        child.stdout.close()
        child.stderr.close()
    assert child.returncode == -signal.SIGKILL
    flushed = last_report(report)

    try:
        open_recording(path)
        raise AssertionError("a truncated file must not open as finished")
    except RecordingError as err:
        assert "nad recover" in str(err)
    scanned = info(path)
    assert scanned.truncated and scanned.messages >= flushed

    out = tmp_path / "recovered.mcap"
    report_ = recover(path, out)
    assert not report_.complete
    assert report_.messages >= flushed > 0
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = list(reader.iter_messages(log_time_order=False))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert summary.statistics.message_count == report_.messages
    assert metadata["nad.run"] == {"scenario": "sigkill"}
    for seq, (schema, channel, msg) in enumerate(messages):  # every message intact, none skipped
        assert channel.topic == ODOMETRY and schema.name == "nad.Odometry.v1"
        assert msg.data == odometry(seq, seq * 1_000_000)
        assert msg.log_time == seq * 1_000_000
    recovered = info(out)
    assert not recovered.truncated and recovered.loss.missing == 0 and recovered.loss.rebuilt
