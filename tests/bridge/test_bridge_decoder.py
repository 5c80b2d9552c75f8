"""Reply parsing: every reply, split reads, malformed lines, pipelining, resync, fuzzing."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nad.services.bridge.protocol import connection as proto
from nad.services.bridge.protocol import errors as perr
from nad.services.bridge.protocol import replies as ans
from nad.services.bridge.protocol import requests as cmd

# deterministic (CI reproducible) and leaves no example database behind
FUZZ = settings(derandomize=True, database=None, deadline=None)

REPLIES = [
    (cmd.SetSpeedPID(1, 2, 3), "a", ans.SpeedPIDAck()),
    (cmd.ReadVersion(), "b,5.02,5.01", ans.VersionReply("5.02", "5.01")),
    (cmd.SetPosition(0, 0), "c", ans.PositionAck()),
    (cmd.SetSpeed(5, 5), "d", ans.SpeedAck()),
    (cmd.ReadSpeed(), "e,-12,40", ans.SpeedReading(-12, 40)),
    (cmd.SetPositionPID(1, 2, 3), "f", ans.PositionPIDAck()),
    (cmd.ResetEncoders(), "g", ans.CountersSetAck()),
    (cmd.ReadEncoders(), "h,123456,-2147483648", ans.EncoderReading(123456, -(2**31))),
    (cmd.SetProfile(), "j", ans.ProfileAck()),
    (cmd.ReadMotionStatus(), "k,1,1,0,0,1,-35", ans.MotionStatus(1, 1, 0, 0, 1, -35)),
    (cmd.SetLed(0, 1), "l", ans.LedAck()),
    (
        cmd.ReadProximity(),
        "n,0,1,2,3,1020,1021,1022,1023",
        ans.ProximityReading((0, 1, 2, 3, 1020, 1021, 1022, 1023)),
    ),
    (
        cmd.ReadAmbient(),
        "o,500,499,498,497,10,20,30,40",
        ans.AmbientReading((500, 499, 498, 497, 10, 20, 30, 40)),
    ),
    (cmd.SetPwm(0, 0), "p", ans.PwmAck()),
    (cmd.GripperVersion(), "t,1,b,3,2", ans.GripperVersionReply(3, 2)),
    (cmd.SetGripper(close=True), "t,1,d", ans.GripperAck()),
    (cmd.SetArm(200), "t,1,e", ans.ArmAck()),
    (cmd.ReadResistivity(), "t,1,f,37", ans.Resistivity(37)),
    (cmd.ReadObjectSensor(), "t,1,g,180", ans.ObjectSensor(180)),
    (cmd.ReadGripper(), "t,1,h,0", ans.GripperPosition(0)),
    (cmd.ReadArm(), "t,1,h,245", ans.ArmPosition(245)),
    (cmd.ReadGripperJumpers(), "t,1,j,3", ans.GripperJumpers(3)),
]
REPLY_IDS = [type(case[0]).__name__ for case in REPLIES]


def drain(conn: proto.Connection) -> list[proto.Event]:
    events = []
    while (event := conn.next_event()) is not proto.NEED_DATA:
        events.append(event)
    return events


@pytest.mark.parametrize(("request_", "line", "expected"), REPLIES, ids=REPLY_IDS)
@pytest.mark.parametrize("ending", [b"\r\n", b"\n", b"\r"], ids=["crlf", "lf", "cr"])
def test_every_reply_split_at_every_byte(request_, line, expected, ending) -> None:
    wire = line.encode() + ending
    for cut in range(len(wire) + 1):
        conn = proto.Connection()
        conn.send(request_)
        conn.feed(wire[:cut])
        early = drain(conn)
        conn.feed(wire[cut:])
        events = early + drain(conn)
        assert events == [expected], (cut, events)
        assert conn.pending == ()


@pytest.mark.parametrize(("request_", "line", "expected"), REPLIES, ids=REPLY_IDS)
def test_every_reply_byte_by_byte(request_, line, expected) -> None:
    conn = proto.Connection()
    conn.send(request_)
    events = []
    for byte in line.encode() + b"\r\n":
        conn.feed(bytes([byte]))
        events += drain(conn)
    assert events == [expected]


MALFORMED = [
    (cmd.ReadProximity(), "h,1,2", perr.WrongLetter),
    (cmd.ReadProximity(), "N", perr.WrongLetter),  # an echo of the command is not a reply
    (cmd.ReadProximity(), "n,1,2,3,4,5,6,7", perr.WrongFieldCount),
    (cmd.ReadProximity(), "n,1,2,3,4,5,6,7,8,9", perr.WrongFieldCount),
    (cmd.ReadProximity(), "n", perr.WrongFieldCount),
    (cmd.ReadProximity(), "n,1,2,3,4,5,6,7,x", perr.NonNumericValue),
    (cmd.ReadProximity(), "n,1,2,3,4,5,6,7,", perr.NonNumericValue),
    (cmd.ReadProximity(), "n,1,2,3,4,5,6,7,+8", perr.NonNumericValue),
    (cmd.ReadProximity(), "n,1,2,3,4,5,6,7,1_0", perr.NonNumericValue),
    (cmd.ReadProximity(), "n,1,2,3,4,5,6,7,1024", perr.ValueOutOfRange),
    (cmd.ReadProximity(), "n,-1,2,3,4,5,6,7,8", perr.ValueOutOfRange),
    (cmd.ReadEncoders(), "h,1", perr.WrongFieldCount),
    (cmd.ReadEncoders(), "h,1,2.5", perr.NonNumericValue),
    (cmd.ReadEncoders(), "h,1,99999999999", perr.ValueOutOfRange),
    (cmd.ReadSpeed(), "e,1,2,3", perr.WrongFieldCount),
    (cmd.SetSpeed(1, 1), "d,0", perr.WrongFieldCount),
    (cmd.SetSpeed(1, 1), "D", perr.WrongLetter),
    (cmd.SetSpeed(1, 1), "z,Protocol error", perr.ProtocolErrorReply),
    (cmd.SetSpeed(1, 1), "z", perr.ProtocolErrorReply),
    (cmd.SetSpeed(1, 1), "Command not found", perr.CommandNotFound),
    (cmd.ReadVersion(), "b,5.02", perr.WrongFieldCount),
    (cmd.ReadMotionStatus(), "k,1,1,0", perr.WrongFieldCount),
    (cmd.ReadArm(), "t,1,g,100", perr.WrongLetter),
    (cmd.ReadArm(), "t,2,h,100", perr.WrongLetter),
    (cmd.ReadArm(), "t,1", perr.WrongLetter),
    (cmd.ReadArm(), "t,1,h", perr.WrongFieldCount),
    (cmd.ReadArm(), "t,1,h,1,0", perr.WrongFieldCount),
    (cmd.ReadArm(), "t,1,h,256", perr.ValueOutOfRange),
    (cmd.ReadArm(), "t,1,h,ab", perr.NonNumericValue),
    (cmd.SetArm(1), "t,1,e,5", perr.WrongFieldCount),
    (cmd.GripperVersion(), "t,1,b,1", perr.WrongFieldCount),
    (cmd.ReadObjectSensor(), "\x00\xff\x7f", perr.WrongLetter),
]


@pytest.mark.parametrize(("request_", "line", "error"), MALFORMED, ids=[m[1] for m in MALFORMED])
def test_malformed_reply_gives_typed_error(request_, line, error) -> None:
    conn = proto.Connection()
    conn.send(request_)
    conn.feed(line.encode("latin-1") + b"\r\n")
    events = drain(conn)
    assert len(events) == 1
    assert type(events[0]) is error
    assert isinstance(events[0], perr.KheperaProtocolError)
    # value errors and error replies answer the request; a wrong letter leaves it outstanding
    assert conn.pending == (() if proto.completes_request(events[0]) else (request_,))
    if hasattr(events[0], "request"):
        assert events[0].request == request_


def test_noise_line_then_real_reply_keeps_alignment() -> None:
    conn = proto.Connection()
    conn.send(cmd.ReadEncoders())
    conn.feed(b"#@!garbage\r\nh,10,20\r\n")
    first, second = drain(conn)
    assert isinstance(first, perr.WrongLetter) and first.expected == "h"
    assert second == ans.EncoderReading(10, 20)


def test_pipelined_replies_match_in_order() -> None:
    conn = proto.Connection()
    requests = [
        cmd.SetSpeed(3, 3),
        cmd.ReadEncoders(),
        cmd.ReadArm(),
        cmd.ReadGripper(),
        cmd.ReadProximity(),
    ]
    wire = b"".join(conn.send(r) for r in requests)
    assert wire == b"D,3,3\nH\nT,1,H,1\nT,1,H,0\nN\n"
    conn.feed(b"d\r\nh,1,2\r\nt,1,h,200\r\nt,1,h,255\r\nn,1,1,1,1,1,1,1,1\r\n")
    assert drain(conn) == [
        ans.SpeedAck(),
        ans.EncoderReading(1, 2),
        ans.ArmPosition(200),
        ans.GripperPosition(255),
        ans.ProximityReading((1,) * 8),
    ]
    assert conn.idle


def test_skipped_reply_is_reported_and_later_reply_still_matches() -> None:
    conn = proto.Connection()
    for r in (cmd.ReadEncoders(), cmd.ReadSpeed(), cmd.ReadProximity()):
        conn.send(r)
    conn.feed(b"n,5,5,5,5,5,5,5,5\r\n")
    events = drain(conn)
    assert [type(e) for e in events] == [perr.MissingReply, perr.MissingReply, ans.ProximityReading]
    assert [e.request for e in events[:2]] == [cmd.ReadEncoders(), cmd.ReadSpeed()]


def test_error_reply_answers_the_head_in_a_pipeline() -> None:
    conn = proto.Connection()
    conn.send(cmd.SetLed(0, 1))
    conn.send(cmd.ReadEncoders())
    conn.feed(b"z,Protocol error\r\nh,7,8\r\n")
    error, reading = drain(conn)
    assert isinstance(error, perr.ProtocolErrorReply) and error.request == cmd.SetLed(0, 1)
    assert reading == ans.EncoderReading(7, 8)


def test_line_without_request_is_unexpected() -> None:
    conn = proto.Connection()
    conn.feed(b"ROM of minirobot KHEPERA\r\n")
    (event,) = drain(conn)
    assert isinstance(event, perr.UnexpectedReply)
    assert not proto.completes_request(event)


def test_empty_lines_and_mixed_endings_are_ignored() -> None:
    conn = proto.Connection()
    conn.send(cmd.ReadEncoders())
    conn.send(cmd.ReadSpeed())
    conn.feed(b"\r\n\r\r\n\nh,1,1\r\r\n\ne,2,2\n\r")
    assert drain(conn) == [ans.EncoderReading(1, 1), ans.SpeedReading(2, 2)]


def test_surrounding_blanks_are_tolerated() -> None:
    conn = proto.Connection()
    conn.send(cmd.ReadEncoders())
    conn.feed(b" h,1,1 \t\r\n")
    assert drain(conn) == [ans.EncoderReading(1, 1)]


def test_overlong_garbage_is_dropped_to_the_next_line_end() -> None:
    conn = proto.Connection(max_line=32)
    conn.send(cmd.ReadEncoders())
    conn.feed(b"x" * 20)
    assert drain(conn) == []
    conn.feed(b"y" * 20)  # now beyond the bound without a line end
    (event,) = drain(conn)
    assert isinstance(event, perr.LineTooLong)
    conn.feed(b"z" * 500)  # still the same runaway line: silently dropped, memory bounded
    assert drain(conn) == []
    assert conn._decoder.buffered == 0
    conn.feed(b"zzz\r\nh,3,4\r\n")
    assert drain(conn) == [ans.EncoderReading(3, 4)]


def test_overlong_complete_line_is_reported() -> None:
    conn = proto.Connection(max_line=16)
    conn.send(cmd.ReadEncoders())
    conn.feed(b"h," + b"1" * 40 + b"\r\nh,1,2\r\n")
    first, second = drain(conn)
    assert isinstance(first, perr.LineTooLong)
    assert second == ans.EncoderReading(1, 2)


def test_unread_input_is_bounded() -> None:
    conn = proto.Connection(max_line=16, max_buffer=64)
    conn.feed(b"a\n" * 32)
    with pytest.raises(perr.BufferOverflow):
        conn.feed(b"b\n")
    assert len(drain(conn)) == 32  # what was accepted is still delivered


def test_pending_requests_are_bounded() -> None:
    conn = proto.Connection(max_pending=2)
    conn.send(cmd.ReadEncoders())
    conn.send(cmd.ReadEncoders())
    with pytest.raises(perr.TooManyPending):
        conn.send(cmd.ReadEncoders())
    assert len(conn.pending) == 2


def test_echo_is_skipped_when_asked() -> None:
    conn = proto.Connection(ignore_echo=True)
    conn.feed(conn.send(cmd.SetSpeed(4, -4)))
    conn.feed(b"d\r\n")
    assert drain(conn) == [ans.SpeedAck()]


def test_reset_forgets_everything() -> None:
    conn = proto.Connection()
    conn.send(cmd.ReadEncoders())
    conn.feed(b"h,1")
    conn.reset()
    assert conn.idle and conn.pending == ()
    conn.feed(b",2\r\n")
    assert isinstance(conn.next_event(), perr.UnexpectedReply)


ALL_REQUESTS = [case[0] for case in REPLIES]


@settings(FUZZ, max_examples=300)
@given(
    requests=st.lists(st.sampled_from(ALL_REQUESTS), max_size=8),
    chunks=st.lists(st.binary(max_size=40), max_size=12),
    max_line=st.integers(min_value=1, max_value=64),
)
def test_fuzz_random_bytes_only_yield_typed_events(requests, chunks, max_line) -> None:
    conn = proto.Connection(max_line=max_line, max_buffer=4096)
    for r in requests:
        conn.send(r)
    for chunk in chunks:
        conn.feed(chunk)
        for event in drain(conn):
            assert isinstance(event, ans.Reply | perr.KheperaProtocolError)
    assert conn._decoder.buffered <= max_line + 40


def _cannot_be_a_reply(garbage: bytes) -> bool:
    """Replies start with a lower-case letter; noise that does not can never be taken for one."""
    text = garbage.strip(b" \t")
    starts_like_reply = text[:1].isalpha() and text[:1].islower()
    return bool(text) and not starts_like_reply and text.lower() != b"command not found"


@settings(FUZZ, max_examples=200)
@given(
    cases=st.lists(st.sampled_from(REPLIES), min_size=1, max_size=6),
    garbage=st.binary(min_size=1, max_size=30).filter(
        lambda b: b"\r" not in b and b"\n" not in b and _cannot_be_a_reply(b)
    ),
    cut=st.integers(min_value=0, max_value=400),
)
def test_fuzz_resync_after_garbage_line(cases, garbage, cut) -> None:
    """A noise line before pipelined replies costs one WrongLetter and no reply."""
    conn = proto.Connection()
    for request_, _, _ in cases:
        conn.send(request_)
    wire = garbage + b"\r\n" + b"".join(line.encode() + b"\r\n" for _, line, _ in cases)
    cut = min(cut, len(wire))
    conn.feed(wire[:cut])
    events = drain(conn)
    conn.feed(wire[cut:])
    events += drain(conn)
    assert isinstance(events[0], perr.WrongLetter)
    assert events[1:] == [expected for _, _, expected in cases]
    assert conn.idle
