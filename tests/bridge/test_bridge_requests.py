"""Every request's bytes on the wire, terminator choice and argument validation."""

from __future__ import annotations

import pytest

from nad.services.bridge.protocol import errors as perr
from nad.services.bridge.protocol import requests as cmd

COMMAND_BYTES = [
    (cmd.SetSpeedPID(3800, 800, 100), b"A,3800,800,100\n"),
    (cmd.ReadVersion(), b"B\n"),
    (cmd.SetPosition(1000, -1000), b"C,1000,-1000\n"),
    (cmd.SetSpeed(10, -10), b"D,10,-10\n"),
    (cmd.SetSpeed(-127, 127), b"D,-127,127\n"),
    (cmd.ReadSpeed(), b"E\n"),
    (cmd.SetPositionPID(3000, 20, 4000), b"F,3000,20,4000\n"),
    (cmd.SetCounters(5, -7), b"G,5,-7\n"),
    (cmd.ResetEncoders(), b"G,0,0\n"),
    (cmd.ReadEncoders(), b"H\n"),
    (cmd.SetProfile(), b"J,20,64,20,64\n"),
    (cmd.SetProfile(30, 10, 40, 20), b"J,30,10,40,20\n"),
    (cmd.ReadMotionStatus(), b"K\n"),
    (cmd.SetLed(1, 2), b"L,1,2\n"),
    (cmd.ReadProximity(), b"N\n"),
    (cmd.ReadAmbient(), b"O\n"),
    (cmd.SetPwm(-255, 100), b"P,-255,100\n"),
    (cmd.GripperVersion(), b"T,1,B\n"),
    (cmd.SetGripper(close=True), b"T,1,D,1\n"),
    (cmd.SetGripper(close=False), b"T,1,D,0\n"),
    (cmd.SetArm(245), b"T,1,E,245\n"),
    (cmd.ReadResistivity(), b"T,1,F\n"),
    (cmd.ReadObjectSensor(), b"T,1,G\n"),
    (cmd.ReadGripper(), b"T,1,H,0\n"),
    (cmd.ReadArm(), b"T,1,H,1\n"),
    (cmd.ReadGripperJumpers(), b"T,1,J\n"),
]


@pytest.mark.parametrize(("request_", "wire"), COMMAND_BYTES, ids=lambda v: repr(v))
def test_command_bytes(request_: cmd.Request, wire: bytes) -> None:
    assert request_.encode() == wire
    assert request_.encode(b"\r") == wire[:-1] + b"\r"
    assert request_.encode(b"\r\n") == wire[:-1] + b"\r\n"


def test_bad_terminator_is_rejected() -> None:
    with pytest.raises(perr.InvalidArgument, match="terminator"):
        cmd.ReadProximity().encode(b";")


@pytest.mark.parametrize(
    "build",
    [
        lambda: cmd.SetSpeed(128, 0),
        lambda: cmd.SetSpeed(0, -128),
        lambda: cmd.SetSpeed(1.5, 0),  # type: ignore[arg-type]
        lambda: cmd.SetSpeed(True, 0),
        lambda: cmd.SetPwm(256, 0),
        lambda: cmd.SetPosition(2**23, 0),
        lambda: cmd.SetLed(2, 1),
        lambda: cmd.SetLed(0, 3),
        lambda: cmd.SetArm(256),
        lambda: cmd.SetArm(-1),
        lambda: cmd.SetGripper(close=1),  # type: ignore[arg-type]
        lambda: cmd.SetProfile(128, 64, 20, 64),
        lambda: cmd.SetSpeedPID(-1, 0, 0),
    ],
)
def test_invalid_arguments_raise_typed_error(build) -> None:
    with pytest.raises(perr.InvalidArgument):
        build()


def test_requests_are_values() -> None:
    assert cmd.SetSpeed(1, 2) == cmd.SetSpeed(1, 2)
    assert cmd.SetSpeed(1, 2) != cmd.SetPwm(1, 2)  # same fields, different command
    assert cmd.ReadArm() != cmd.ReadGripper()
    assert {cmd.ReadArm(), cmd.ReadArm()} == {cmd.ReadArm()}


def test_all_errors_share_one_base() -> None:
    found = [
        obj
        for obj in vars(perr).values()
        if isinstance(obj, type) and issubclass(obj, Exception) and obj.__module__ == perr.__name__
    ]
    assert len(found) > 10
    for obj in found:
        assert issubclass(obj, perr.KheperaProtocolError), obj.__name__
