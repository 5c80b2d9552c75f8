"""The motion process dies: the robot's wheels stop within the bridge's deadman time.

Measured on the emulated robot's side: from the last non-zero wheel command it was given to the
stop (D,0,0) it receives.
"""

from __future__ import annotations

import signal
import time

import pytest

from nad.bus_schemas import UNSTAMPED, ActiveBehavior, Behaviors
from nad.services.bridge.emulator.emulation import EmulatedKhepera
from nad.services.runtime import Node

DEADMAN = 0.2
POLL = 0.05  # the bridge's default 20 Hz


@pytest.fixture
def emu(tmp_path):
    with EmulatedKhepera(link_path=str(tmp_path / "khepera")) as emulated:
        yield emulated


def test_wheels_stop_within_the_deadman_when_motion_is_killed(bus, procs, emu):
    procs.service("bridge", "--port", emu.path, "--deadman", str(DEADMAN))
    motion = procs.python("motion", "-m", "nad.services.motion")
    with Node("console") as node:
        assert not node.wait_for(["bridge", "motion"], 20)
        behaviors = node.publisher("org/behaviors")
        assert behaviors.wait_matched(), "motion's subscription never matched"
        # Exploration turns the robot on the spot: non-zero wheel speeds every tick.
        behaviors.publish(
            Behaviors(
                header=UNSTAMPED,
                step=0,
                active=[ActiveBehavior(61, "exploreTarget", 0.1)],
                target_color="green",
            )
        )
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and emu.robot.left_speed == 0:
            node.poll(0.05)
        assert emu.robot.left_speed != 0, procs.errors("bridge") + procs.errors("motion")
        time.sleep(0.5)  # steady driving
        motion.send_signal(signal.SIGKILL)
        motion.wait(timeout=5)
        deadline = time.monotonic() + DEADMAN + 10  # the bridge's deadman stops the wheels
        while time.monotonic() < deadline and emu.robot.left_speed != 0:
            node.poll(0.05)
    wheels = emu.commands("wheels")
    moving = [t for t, v in wheels if v != (0.0, 0.0)]
    stops = [t for t, v in wheels if v == (0.0, 0.0) and t > moving[-1]]
    assert stops, "the wheels were never stopped"
    delay = stops[0] - moving[-1]
    assert DEADMAN * 0.7 <= delay <= DEADMAN + POLL + 0.1, delay
    assert emu.robot.left_speed == emu.robot.right_speed == 0.0
