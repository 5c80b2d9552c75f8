"""Every request's bytes on the wire, terminator choice and argument validation."""

from __future__ import annotations

import pytest

from services.bridge import protocol as p

COMMAND_BYTES = [
    (p.SetSpeedPID(3800, 800, 100), b"A,3800,800,100\n"),
    (p.ReadVersion(), b"B\n"),
    (p.SetPosition(1000, -1000), b"C,1000,-1000\n"),
    (p.SetSpeed(10, -10), b"D,10,-10\n"),
    (p.SetSpeed(-127, 127), b"D,-127,127\n"),
    (p.ReadSpeed(), b"E\n"),
    (p.SetPositionPID(3000, 20, 4000), b"F,3000,20,4000\n"),
    (p.SetCounters(5, -7), b"G,5,-7\n"),
    (p.ResetEncoders(), b"G,0,0\n"),
    (p.ReadEncoders(), b"H\n"),
    (p.SetProfile(), b"J,20,64,20,64\n"),
    (p.SetProfile(30, 10, 40, 20), b"J,30,10,40,20\n"),
    (p.ReadMotionStatus(), b"K\n"),
    (p.SetLed(1, 2), b"L,1,2\n"),
    (p.ReadProximity(), b"N\n"),
    (p.ReadAmbient(), b"O\n"),
    (p.SetPwm(-255, 100), b"P,-255,100\n"),
    (p.GripperVersion(), b"T,1,B\n"),
    (p.SetGripper(close=True), b"T,1,D,1\n"),
    (p.SetGripper(close=False), b"T,1,D,0\n"),
    (p.SetArm(245), b"T,1,E,245\n"),
    (p.ReadResistivity(), b"T,1,F\n"),
    (p.ReadObjectSensor(), b"T,1,G\n"),
    (p.ReadGripper(), b"T,1,H,0\n"),
    (p.ReadArm(), b"T,1,H,1\n"),
    (p.ReadGripperJumpers(), b"T,1,J\n"),
]


@pytest.mark.parametrize(("request_", "wire"), COMMAND_BYTES, ids=lambda v: repr(v))
def test_command_bytes(request_: p.Request, wire: bytes) -> None:
    assert request_.encode() == wire
    assert request_.encode(b"\r") == wire[:-1] + b"\r"
    assert request_.encode(b"\r\n") == wire[:-1] + b"\r\n"


def test_bad_terminator_is_rejected() -> None:
    with pytest.raises(p.InvalidArgument, match="terminator"):
        p.ReadProximity().encode(b";")


@pytest.mark.parametrize(
    "build",
    [
        lambda: p.SetSpeed(128, 0),
        lambda: p.SetSpeed(0, -128),
        lambda: p.SetSpeed(1.5, 0),  # type: ignore[arg-type]
        lambda: p.SetSpeed(True, 0),
        lambda: p.SetPwm(256, 0),
        lambda: p.SetPosition(2**23, 0),
        lambda: p.SetLed(2, 1),
        lambda: p.SetLed(0, 3),
        lambda: p.SetArm(256),
        lambda: p.SetArm(-1),
        lambda: p.SetGripper(close=1),  # type: ignore[arg-type]
        lambda: p.SetProfile(128, 64, 20, 64),
        lambda: p.SetSpeedPID(-1, 0, 0),
    ],
)
def test_invalid_arguments_raise_typed_error(build) -> None:
    with pytest.raises(p.InvalidArgument):
        build()


def test_requests_are_values() -> None:
    assert p.SetSpeed(1, 2) == p.SetSpeed(1, 2)
    assert p.SetSpeed(1, 2) != p.SetPwm(1, 2)  # same fields, different command
    assert p.ReadArm() != p.ReadGripper()
    assert {p.ReadArm(), p.ReadArm()} == {p.ReadArm()}


def test_all_errors_share_one_base() -> None:
    for name in p.__all__:
        obj = getattr(p, name)
        if isinstance(obj, type) and issubclass(obj, Exception):
            assert issubclass(obj, p.KheperaProtocolError), name
