"""The recorder and the replayer as bus services, in separate processes."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time

from nad.bus_schemas import UNSTAMPED, GoalStatus, Odometry, Proximity, decode
from nad.services.recorder.reader import info, open_recording
from nad.services.recorder.recover import recover
from nad.services.runtime import Node
from tests.helpers.procs import REPO
from tests.helpers.waits import poll_until


def _wait_for(node: Node, service: str) -> None:
    """Up and subscribed: its token is declared after its subscriptions."""
    assert not node.wait_for([service], timeout_s=20), f"{service} did not come up"


def _wait_recorded(procs, n: int, timeout_s: float = 60.0) -> None:
    """Until the recorder has written ``n`` messages (its ``--progress`` line, once a second), so
    that a SIGTERM, after which it takes nothing new, finds nothing on its way; on a timeout the
    test's own count shows what is missing."""

    def written() -> bool:
        counts = re.findall(r"(\d+) msgs ", procs.errors("recorder"))
        return bool(counts) and int(counts[-1]) >= n

    poll_until(written, timeout_s, 0.1)


def _on_disk(path, key: str, n: int, copy, timeout_s: float = 30.0) -> bool:
    """Until the file being written holds ``n`` messages of ``key`` (a flush wrote them): each
    look recovers what it has so far into ``copy`` and counts them."""

    def held() -> bool:
        if not path.exists():
            return False
        recover(path, copy, overwrite=True)
        return sum(1 for m in open_recording(copy) if m.key == key) >= n

    return bool(poll_until(held, timeout_s, 0.1))


def _proximity(pub, i: int, stamp: int | None = None):
    return pub.publish(Proximity(header=UNSTAMPED, values=[i % 1024] * 8, angles=[0.0] * 8), stamp)


def test_load_every_message_is_recorded_or_reported(bus, procs, tmp_path):
    out = tmp_path / "load.mcap"
    rec = procs.service("recorder", "-o", str(out), "--progress")
    n = 100_000
    with Node("loadgen") as node:
        _wait_for(node, "recorder")
        pub = node.publisher("sensors/proximity")
        t0 = time.monotonic()
        for i in range(n):
            _proximity(pub, i)
            if i % 1000 == 999:  # offered at about 20,000 msg/s at most (the write rate the
                # recorder sustains is bench/bench_recorder.py's figure, not a timed test's)
                ahead = t0 + (i + 1) / 20_000 - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
        _wait_recorded(procs, n)
    rec.send_signal(signal.SIGTERM)
    assert rec.wait(timeout=60) == 0
    summary = info(out)
    ch = {c.key: c for c in summary.channels}["nad/khepera/sensors/proximity"]
    missing = summary.loss.lost
    assert ch.messages + missing == n
    assert missing == 0, summary.format()


def test_sigkill_then_recover_keeps_everything_flushed(bus, procs, tmp_path):
    out = tmp_path / "killed.mcap"
    rec = procs.service(
        "recorder",
        "-o",
        str(out),
        "--no-progress",
        "--flush-interval",
        "0.2",
    )
    with Node("pub") as node:
        _wait_for(node, "recorder")
        pub = node.publisher("sensors/proximity")
        for i in range(2000):
            _proximity(pub, i)
        assert _on_disk(out, "nad/khepera/sensors/proximity", 2000, tmp_path / "seen.mcap")
    rec.send_signal(signal.SIGKILL)
    rec.wait(timeout=10)
    fixed = tmp_path / "fixed.mcap"
    r = subprocess.run(
        [sys.executable, "-m", "nad.tools.nad", "recover", str(out), "-o", str(fixed)],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr + r.stdout
    msgs = [m for m in open_recording(fixed) if m.key == "nad/khepera/sensors/proximity"]
    assert len(msgs) == 2000


def test_replay_at_rate_4_reproduces_the_messages_in_a_quarter_of_the_time(bus, procs, tmp_path):
    out = tmp_path / "rec.mcap"
    rec = procs.service("recorder", "-o", str(out), "--progress")
    with Node("pub") as node:
        _wait_for(node, "recorder")
        pub = node.publisher("sensors/odometry")
        for i in range(50):
            pub.publish(
                Odometry(header=UNSTAMPED, left=i * 0.01, right=0.0, x=0.0, y=0.0, theta=0.0)
            )
            time.sleep(0.02)  # the recording's span: about a second
        _wait_recorded(procs, 50)
    rec.send_signal(signal.SIGTERM)
    assert rec.wait(timeout=30) == 0
    recorded = [m.payload for m in open_recording(out) if m.key.endswith("sensors/odometry")]
    span = (
        max(m.log_time for m in open_recording(out)) - min(m.log_time for m in open_recording(out))
    ) / 1e9
    assert len(recorded) == 50 and span > 0.9

    got: list[tuple[float, bytes]] = []
    with Node("checker") as node:
        node.subscribe_raw(
            "nad/khepera/sensors/odometry", lambda _k, p, _e: got.append((time.monotonic(), p))
        )
        procs.nad(
            "replay",
            "replay",
            str(out),
            "--rate",
            "4",
            "--delay",
            "1.0",
            "--no-progress",
        )
        deadline = time.monotonic() + 20
        while len(got) < 50 and time.monotonic() < deadline:
            node.poll(0.05)
    assert [p for _, p in got] == recorded
    took = got[-1][0] - got[0][0]
    assert span / 4 * 0.7 < took < span / 4 * 1.6, (span, took)


def test_random_bytes_on_the_bus_are_recorded_as_malformed_and_logged(bus, procs, tmp_path):
    """1,000 random-byte messages (zenoh's default encoding) between two real ones: `nad info`
    counts them malformed, keeps them on malformed/<key>, and the duration is the stamps' span
    (it was once 1.8e9 s: headerless messages got the receive time while the stamps were sim time)."""
    import random

    out = tmp_path / "junk.mcap"
    rec = procs.service("recorder", "-o", str(out), "--progress", "--no-foxglove")
    rng = random.Random(16)
    with Node("junk") as node:
        _wait_for(node, "recorder")
        pub = node.publisher("sensors/proximity")
        key = pub.key
        first = _proximity(
            pub, 0
        ).header.stamp  # wall clock, as every node here without a sim clock
        for _ in range(1000):
            node.session.put(key, bytes(rng.randrange(256) for _ in range(rng.randrange(1, 64))))
        last = _proximity(pub, 1).header.stamp
        _wait_recorded(procs, 1002)
    rec.send_signal(signal.SIGTERM)
    assert rec.wait(timeout=30) == 0
    summary = info(out)
    channels = {c.key: c.messages for c in summary.channels if "proximity" in c.key}
    assert channels == {key: 2, "malformed/" + key: 1000}, summary.format()
    assert summary.loss.malformed == {key: 1000}
    assert summary.start_ns <= first and summary.end_ns >= last and summary.duration_s < 60
    assert "malformed payload recorded unparsed" in procs.errors("recorder")


def test_a_recorder_started_late_gets_the_goal_status_sent_before_it_once_and_in_order(
    bus, procs, tmp_path
):
    """The goal's status is a kept topic: a recorder that comes up after "active" was published
    fetches it from the publisher's history, ahead of what it hears live, and writes each once."""
    out = tmp_path / "late.mcap"
    key = "nad/khepera/org/goal/status"

    def status(state: str, step: int) -> GoalStatus:
        return GoalStatus(header=UNSTAMPED, goal="deliver", params={}, state=state, step=step)

    with Node("organization") as node:
        pub = node.publisher("org/goal/status")
        pub.publish(status("active", 0), 1_000)
        pub.publish(status("regenerated", 5), 2_000)  # both before any recorder is up
        rec = procs.service("recorder", "-o", str(out))
        _wait_for(node, "recorder")
        assert pub.wait_matched(timeout_s=20), "the recorder's subscription is not known"
        pub.publish(status("reached", 9), 3_000)
        assert _on_disk(out, key, 3, tmp_path / "copy.mcap"), procs.errors("recorder")[-2000:]
    rec.send_signal(signal.SIGTERM)
    assert rec.wait(timeout=60) == 0
    got = [decode(GoalStatus, m.payload, m.key) for m in open_recording(out) if m.key == key]
    assert [(s.state, s.header.seq) for s in got] == [
        ("active", 0),
        ("regenerated", 1),
        ("reached", 2),
    ]
    assert info(out).loss.lost == 0
