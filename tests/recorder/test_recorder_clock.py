"""One clock per file: a message stamped on the other clock is placed at the file's time."""

from __future__ import annotations

import nad.bus_schemas as bus
from nad.services.foxglove.derive import Deriver
from nad.services.recorder import RecordingWriter, info, open_recording
from nad.services.recorder.clock import WALL_CLOCK_NS, FileClock, clock_of
from tests.recorder.recorder_helpers import CLOCK, PROXIMITY, clock, header, proximity, read_file

ROUTER_LOG = bus.topic("log").key(bus.NO_ROBOT)
WALL = 1_797_774_556_000_000_000  # a wall-clock stamp of today


def log_line(seq: int, stamp: int, source: str = "router") -> bytes:
    return bus.encode(
        bus.LogLine(
            header=header(seq, stamp, source),
            level="info",
            name=source,
            message="stopping",
            file="x.py",
            line=1,
        )
    )


def record(path, messages, derive=False):
    deriver = Deriver()
    with RecordingWriter(path, metadata={}) as w:
        for key, payload in messages:
            w.write(key, payload, receive_ns=WALL)
            for d in deriver.feed(key, payload) if derive else ():
                s = d.message.get_schema()
                w.write_derived(
                    d.topic, (s.name, s.encoding, s.data), d.message.encode(), d.log_time, WALL
                )
    return w


def test_the_stamp_says_the_clock():
    assert clock_of(0) == clock_of(WALL_CLOCK_NS - 1) == "sim" and clock_of(WALL) == "wall"
    c = FileClock()
    assert c.waits(WALL, log_line=True) and not c.is_foreign(WALL)
    c.decide(WALL, log_line=True)
    assert c.kind is None  # a wall-clock log line does not decide
    c.decide(5, log_line=False)
    assert c.kind == "sim" and c.is_foreign(WALL) and not c.waits(WALL, log_line=True)


def test_a_wall_clock_log_line_among_sim_time_goes_at_the_sim_time(tmp_path):
    path = tmp_path / "run.mcap"
    messages = [
        (CLOCK, clock(0, 0)),
        (PROXIMITY, proximity(0, 1_000)),
        (ROUTER_LOG, log_line(0, WALL)),
        (CLOCK, clock(1, 45_000_000)),
        (PROXIMITY, proximity(1, 45_000_000)),
    ]
    w = record(path, messages, derive=True)
    assert w.file_clock.kind == "sim" and w.file_clock.foreign == 1
    summary = info(path)
    assert (summary.start_ns, summary.end_ns) == (0, 45_000_000)  # not 56 years
    _, stored, _ = read_file(path)
    at = {ch.topic: m.log_time for _, ch, m in stored if ch.topic.endswith("log")}
    assert at == {ROUTER_LOG: 1_000, "foxglove/log": 1_000}  # the newest sim time then
    replayed = [
        (m.key, m.payload) for m in open_recording(path) if not m.key.startswith("foxglove/")
    ]
    assert sorted(replayed) == sorted(messages)  # payloads unchanged


def test_a_wall_clock_log_line_before_the_first_tick_waits_for_it(tmp_path):
    path = tmp_path / "run.mcap"
    messages = [(ROUTER_LOG, log_line(0, WALL)), (CLOCK, clock(0, 7)), (PROXIMITY, proximity(0, 9))]
    record(path, messages, derive=True)
    _, stored, _ = read_file(path)
    assert {m.log_time for _, _, m in stored} == {7, 9}
    assert info(path).loss.lost == 0


def test_a_wall_clock_run_keeps_its_stamps_and_places_sim_time_lines(tmp_path):
    path = tmp_path / "robot.mcap"
    record(
        path,
        [
            (ROUTER_LOG, log_line(0, WALL)),
            (PROXIMITY, proximity(0, WALL + 10)),
            ("nad/khepera/log", log_line(0, 0, "organization")),
            (PROXIMITY, proximity(1, WALL + 20)),
        ],
    )
    _, stored, _ = read_file(path)
    assert [m.log_time for _, _, m in stored] == [WALL + 10, WALL, WALL + 10, WALL + 20]


def test_only_wall_clock_log_lines_keep_their_own_stamps(tmp_path):
    path = tmp_path / "logs.mcap"
    record(path, [(ROUTER_LOG, log_line(0, WALL)), (ROUTER_LOG, log_line(1, WALL + 5))])
    _, stored, _ = read_file(path)
    assert [m.log_time for _, _, m in stored] == [WALL, WALL + 5]
