"""KheperaLink over pyserial: loop:// with a scripted far end, and the emulator on a real pty."""

from __future__ import annotations

import os
import random
import threading
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import serial

from nad.services.bridge.emulator.fake_robot import KinematicRobot
from nad.services.bridge.emulator.firmware import FirmwareEmulator
from nad.services.bridge.emulator.pty_port import PtyPort
from nad.services.bridge.protocol import errors as perr
from nad.services.bridge.protocol import replies as ans
from nad.services.bridge.protocol import requests as cmd
from nad.services.bridge.transport import KheperaLink


class Responder:
    """The far end of the wire: the emulator, optionally muted or prefixed with garbage."""

    def __init__(self, robot: KinematicRobot) -> None:
        self.emulator = FirmwareEmulator(robot)
        self.muted = False
        self.garbage = b""

    def __call__(self, data: bytes) -> bytes:
        if self.muted:
            return b""
        reply, self.garbage = self.garbage + self.emulator.receive(data), b""
        return reply


class AnsweringLoop:
    """pyserial's loop:// port whose writes are answered by ``answer`` (the loop echoes too)."""

    def __init__(self, port: Any, answer: Callable[[bytes], bytes]) -> None:
        self._port = port
        self._answer = answer

    def write(self, data: bytes) -> int:
        written = self._port.write(data)
        self._port.write(self._answer(bytes(data)))
        return written

    def __getattr__(self, name: str) -> Any:
        return getattr(self._port, name)


@pytest.fixture
def robot() -> KinematicRobot:
    return KinematicRobot(proximity_values=[100, 200, 300, 400, 500, 600, 700, 800])


@pytest.fixture
def responder(robot: KinematicRobot) -> Responder:
    return Responder(robot)


@pytest.fixture
def loop_link(responder: Responder) -> Iterator[KheperaLink]:
    def factory(url: str, **kwargs: Any) -> AnsweringLoop:
        return AnsweringLoop(serial.serial_for_url(url, **kwargs), responder)

    link = KheperaLink("loop://", ignore_echo=True, timeout=1.0, serial_factory=factory)
    link.open()
    yield link
    link.close()


@pytest.fixture
def pty(responder: Responder) -> Iterator[PtyPort]:
    port = PtyPort(responder)
    port.start()
    yield port
    port.close()


@pytest.fixture
def pty_link(pty: PtyPort) -> Iterator[KheperaLink]:
    link = KheperaLink(pty.slave_path, timeout=1.0)
    link.open()
    yield link
    link.close()


EXPECTED_PROXIMITY = ans.ProximityReading((100, 200, 300, 400, 500, 600, 700, 800))


# --- loop:// ------------------------------------------------------------------------------------


def test_loop_request_reply(loop_link: KheperaLink, robot: KinematicRobot) -> None:
    assert loop_link.request(cmd.ReadProximity()) == EXPECTED_PROXIMITY
    assert loop_link.request(cmd.SetSpeed(10, 20)) == ans.SpeedAck()
    robot.advance(1.0)
    assert loop_link.request(cmd.ReadEncoders()) == ans.EncoderReading(1000, 2000)


def test_loop_pipeline(loop_link: KheperaLink) -> None:
    replies = loop_link.pipeline(
        [cmd.SetArm(245), cmd.ReadArm(), cmd.ReadGripper(), cmd.ReadSpeed()]
    )
    assert replies == [
        ans.ArmAck(),
        ans.ArmPosition(150),
        ans.GripperPosition(255),
        ans.SpeedReading(0, 0),
    ]


def test_loop_echo_without_ignore_is_a_typed_error(responder: Responder) -> None:
    link = KheperaLink(
        "loop://",
        timeout=0.15,
        serial_factory=lambda url, **kw: AnsweringLoop(serial.serial_for_url(url, **kw), responder),
    )
    with link, pytest.raises(perr.WrongLetter) as caught:
        link.request(cmd.ReadEncoders())
    assert caught.value.line == "H"
    assert link.errors == 1


def test_loop_timeout_then_recovery(loop_link: KheperaLink, responder: Responder) -> None:
    responder.muted = True
    with pytest.raises(perr.LinkTimeout):
        loop_link.request(cmd.ReadProximity(), timeout=0.1)
    assert loop_link.timeouts == 1
    responder.muted = False
    assert loop_link.request(cmd.ReadProximity()) == EXPECTED_PROXIMITY


def test_loop_garbage_then_normal(loop_link: KheperaLink, responder: Responder) -> None:
    responder.garbage = b"\x00\xff#noise\r\n"
    with pytest.raises(perr.WrongLetter):
        loop_link.request(cmd.ReadProximity())
    assert loop_link.request(cmd.ReadProximity()) == EXPECTED_PROXIMITY
    assert loop_link.request(cmd.ReadArm()) == ans.ArmPosition(150)


def test_loop_protocol_error_reply(loop_link: KheperaLink) -> None:
    # the emulator refuses an unknown turret: typed error, link stays usable
    class ProbeCamera(cmd.TurretRequest):
        TURRET_ID = 2
        SUB = "B"
        REPLY = ans.GripperVersionReply
        VALUE_COUNT = 2

    with pytest.raises(perr.ProtocolErrorReply):
        loop_link.request(ProbeCamera())
    results = loop_link.pipeline([ProbeCamera(), cmd.ReadArm()], return_errors=True)
    assert isinstance(results[0], perr.ProtocolErrorReply) and results[1] == ans.ArmPosition(150)


def test_closed_link_and_bad_url_raise_link_closed(loop_link: KheperaLink) -> None:
    loop_link.close()
    with pytest.raises(perr.LinkClosed):
        loop_link.request(cmd.ReadEncoders())
    loop_link.reopen()
    assert loop_link.reconnects == 1
    assert loop_link.request(cmd.ReadProximity()) == EXPECTED_PROXIMITY
    with pytest.raises(perr.LinkClosed, match="cannot open"):
        KheperaLink("/nonexistent/ttyKhepera").open()


# --- the emulator on a real pty -----------------------------------------------------------------


def test_pty_request_reply_and_motion(pty_link: KheperaLink, robot: KinematicRobot) -> None:
    assert pty_link.request(cmd.ReadVersion()) == ans.VersionReply("5.02", "5.01")
    assert pty_link.request(cmd.ResetEncoders()) == ans.CountersSetAck()
    assert pty_link.request(cmd.SetSpeed(-5, 5)) == ans.SpeedAck()
    robot.advance(0.2)
    assert pty_link.request(cmd.ReadEncoders()) == ans.EncoderReading(-100, 100)


def test_pty_pipeline_many(pty_link: KheperaLink) -> None:
    requests = [cmd.ReadProximity(), cmd.ReadEncoders(), cmd.ReadObjectSensor(), cmd.ReadArm()] * 10
    replies = pty_link.pipeline(requests)
    assert [type(r) for r in replies] == [r.REPLY for r in requests]
    assert replies[0] == replies[4] == EXPECTED_PROXIMITY


@pytest.mark.parametrize("terminator", [b"\r", b"\r\n"])
def test_pty_other_terminators(pty: PtyPort, terminator: bytes) -> None:
    with KheperaLink(pty.slave_path, terminator=terminator) as link:
        assert link.pipeline([cmd.ReadArm(), cmd.ReadProximity()]) == [
            ans.ArmPosition(150),
            EXPECTED_PROXIMITY,
        ]


def test_pty_timeout_when_silent_then_recovery(pty_link: KheperaLink, responder: Responder) -> None:
    responder.muted = True
    with pytest.raises(perr.LinkTimeout):
        pty_link.request(cmd.ReadEncoders(), timeout=0.1)
    with pytest.raises(perr.LinkTimeout):
        pty_link.pipeline([cmd.ReadEncoders(), cmd.ReadArm()], timeout=0.1)
    assert pty_link.timeouts == 2
    responder.muted = False
    assert pty_link.request(cmd.ReadProximity()) == EXPECTED_PROXIMITY


def test_pty_paused_pump_then_resumed(pty: PtyPort, pty_link: KheperaLink) -> None:
    """The emulator stops reading (commands queue up in the pty), then answers them all late."""
    pty.stop()
    with pytest.raises(perr.LinkTimeout):
        pty_link.request(cmd.ReadArm(), timeout=0.1)
    pty.start()
    outcomes: list[object] = []
    for _ in range(4):
        try:
            outcomes.append(pty_link.request(cmd.ReadProximity()))
        except perr.KheperaProtocolError as error:  # the late arm reply may fail one exchange
            outcomes.append(error)
    assert sum(isinstance(o, perr.WrongLetter) for o in outcomes) <= 1
    assert outcomes[-2:] == [EXPECTED_PROXIMITY] * 2


def test_pty_paused_pump_tolerant_link_skips_late_reply(pty: PtyPort) -> None:
    with KheperaLink(pty.slave_path, timeout=1.0, tolerate_noise=True) as link:
        pty.stop()
        with pytest.raises(perr.LinkTimeout):
            link.request(cmd.ReadArm(), timeout=0.1)
        pty.start()
        assert link.request(cmd.ReadProximity(), timeout=1.0) == EXPECTED_PROXIMITY
        assert link.request(cmd.ReadProximity()) == EXPECTED_PROXIMITY


def test_tolerant_link_counts_noise_and_returns_the_reply(
    loop_link: KheperaLink, responder: Responder
) -> None:
    loop_link.tolerate_noise = True
    responder.garbage = b"#noise\r\n"
    assert loop_link.request(cmd.ReadArm()) == ans.ArmPosition(150)
    assert loop_link.errors == 1 and isinstance(loop_link.last_error, perr.WrongLetter)


def test_pty_garbage_then_normal_readings(pty_link: KheperaLink, responder: Responder) -> None:
    noise = random.Random(7).randbytes(64)  # fixed noise: the test stays reproducible
    responder.garbage = noise.replace(b"\r", b"").replace(b"\n", b"") + b"\r\n"
    with pytest.raises(perr.KheperaProtocolError):
        pty_link.request(cmd.ReadProximity())
    assert pty_link.errors == 1
    assert pty_link.request(cmd.ReadProximity()) == EXPECTED_PROXIMITY
    responder.garbage = b"n,1,2\r\n"  # a truncated reply where the real one should be
    with pytest.raises(perr.WrongFieldCount):
        pty_link.request(cmd.ReadProximity())
    assert pty_link.request(cmd.ReadProximity()) == EXPECTED_PROXIMITY


def test_pty_client_reopen(pty: PtyPort, pty_link: KheperaLink) -> None:
    pty_link.close()
    assert not pty_link.is_open
    pty_link.reopen()
    assert pty_link.request(cmd.ReadArm()) == ans.ArmPosition(150)


def test_pty_emulator_gone_then_back(responder: Responder, tmp_path) -> None:
    port = PtyPort(responder, link_path=str(tmp_path / "khepera"))
    port.start()
    try:
        with KheperaLink(port.slave_path, timeout=1.0) as link:
            assert link.request(cmd.ReadArm()) == ans.ArmPosition(150)
            port.close()
            with pytest.raises(perr.LinkClosed):
                link.request(cmd.ReadArm())
            assert not link.is_open
            port.open()
            port.start()
            assert os.path.islink(tmp_path / "khepera")  # same path for clients, new device
            link.reopen()
            assert link.request(cmd.ReadArm()) == ans.ArmPosition(150)
    finally:
        port.close()
    assert not os.path.exists(tmp_path / "khepera")


def test_link_is_safe_to_share_between_threads(pty_link: KheperaLink) -> None:
    failures: list[BaseException] = []

    def worker(request_: cmd.Request, expected: ans.Reply) -> None:
        try:
            for _ in range(20):
                assert pty_link.request(request_, timeout=1.0) == expected
        except BaseException as error:  # collected and re-checked in the main thread
            failures.append(error)

    threads = [
        threading.Thread(target=worker, args=(cmd.ReadProximity(), EXPECTED_PROXIMITY)),
        threading.Thread(target=worker, args=(cmd.ReadArm(), ans.ArmPosition(150))),
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=10)
    assert failures == []
