"""The SerialLoop without the bus (a list as its sink) against the emulated robot on a pty."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Iterator

import pytest

from nad.bus_schemas import Message, topic
from nad.services.bridge.emulator.emulation import EmulatedKhepera
from nad.services.bridge.loop import LoopSettings, SerialLoop
from nad.services.bridge.transport import KheperaLink
from tests.bridge.emulated import without_turret
from tests.helpers.waits import poll_until


class ListSink:
    """The bridge loop's sink: keeps what it publishes, checking each message's type."""

    def __init__(self) -> None:
        self.published: list[tuple[str, Message]] = []

    def publish(self, suffix: str, stamp: int, msg: Message) -> None:
        assert stamp > 0 and type(msg) is topic(suffix).type
        self.published.append((suffix, msg))

    def of(self, suffix: str) -> list[Message]:
        return [f for s, f in list(self.published) if s == suffix]


@pytest.fixture
def emu(tmp_path) -> Iterator[EmulatedKhepera]:
    with EmulatedKhepera(link_path=str(tmp_path / "khepera")) as emulated:
        yield emulated


def wait_for(done, timeout_s: float = 10.0) -> bool:
    return bool(poll_until(done, timeout_s))


def make_loop(emu: EmulatedKhepera, **settings) -> tuple[SerialLoop, ListSink]:
    sink = ListSink()
    link = KheperaLink(emu.path, timeout=0.2, max_resync=0.25)
    return SerialLoop(link, sink, LoopSettings(**settings)), sink


def test_robot_without_gripper_turret_still_publishes_the_base(emu, caplog) -> None:
    caplog.set_level(logging.WARNING, logger="bridge")
    without_turret(emu)
    loop, sink = make_loop(emu)
    loop.start()
    try:
        assert wait_for(lambda: len(sink.of("sensors/odometry")) >= 5)
    finally:
        loop.stop()
    assert len(sink.of("sensors/proximity")) >= 5 and sink.of("sensors/gripper") == []
    degraded = [f for f in sink.of("bridge/status") if f.state == "degraded"]
    assert degraded and "refused" in degraded[0].message
    assert sink.of("bridge/status")[-1].state == "stopped"
    assert sum("degraded" in r.getMessage() for r in caplog.records) == 1


def test_stop_stops_the_wheels_and_survives_a_vanished_device(emu) -> None:
    loop, sink = make_loop(emu, deadman_s=60.0)
    loop.start()
    loop.on_wheels(0.2, 0.2)
    assert wait_for(lambda: emu.robot.left_speed > 0)
    loop.stop()
    assert emu.commands("wheels")[-1][1] == (0.0, 0.0)
    assert not loop.link.is_open

    loop, sink = make_loop(emu)
    loop.start()
    assert wait_for(lambda: sink.of("sensors/proximity"))
    emu.unplug()
    started = time.monotonic()
    loop.stop()  # cannot reach the robot: says so, does not hang or raise
    assert time.monotonic() - started < 2.0
    assert sink.of("bridge/status")[-1].state == "stopped"


def test_bad_command_values_are_ignored(emu) -> None:
    loop, sink = make_loop(emu)
    loop.on_wheels(math.nan, 0.1)
    loop.on_arm(math.nan)
    loop.on_gripper("squeeze")
    assert loop.rejected_commands == 3
    loop.on_wheels(0.1, 0.1)
    loop.start()
    try:
        assert wait_for(lambda: emu.robot.left_speed > 0)
    finally:
        loop.stop()
    assert all(not math.isnan(v) for _, pair in emu.commands("wheels") for v in pair)


def test_device_missing_at_start_is_waited_for(emu) -> None:
    emu.unplug()
    loop, sink = make_loop(emu)
    loop.start()
    try:
        assert wait_for(lambda: any(f.state == "disconnected" for f in sink.of("bridge/status")))
        assert "cannot open" in sink.of("bridge/status")[-1].message
        emu.plug()
        assert wait_for(lambda: sink.of("sensors/proximity"))
    finally:
        loop.stop()
    states = [f.state for f in sink.of("bridge/status")]
    assert states[0] == "connecting" and "ok" in states and states[-1] == "stopped"
