"""``nad-bridge`` as a process: SIGTERM stops the wheels, --probe, nad bridge (its argument
errors: tests/runtime/test_usage_before_bus.py)."""

from __future__ import annotations

import io
import signal
import subprocess
import sys
import time
from collections import defaultdict

import pytest

from nad.bus_schemas import UNSTAMPED, WheelCommand
from nad.services.bridge import cli
from nad.services.bridge.emulator.emulation import EmulatedKhepera
from nad.services.bridge.emulator.fake_robot import KinematicRobot
from nad.services.bridge.probe import probe
from nad.services.runtime import Node
from tests.bridge.emulated import without_turret
from tests.helpers.commands import run_command
from tests.helpers.procs import REPO

BRIDGE = [sys.executable, "-m", "nad.services.bridge"]


@pytest.fixture
def emu(tmp_path):
    robot = KinematicRobot(proximity_values=[11, 22, 33, 44, 55, 66, 77, 88])
    with EmulatedKhepera(robot, link_path=str(tmp_path / "khepera")) as emulated:
        yield emulated


def test_sigterm_stops_the_wheels_and_exits_quickly(bus, procs, emu) -> None:
    heard: dict[str, list] = defaultdict(list)
    with Node("listener", alive=False) as node:
        for suffix in ("sensors/proximity", "bridge/status"):
            node.subscribe(suffix, lambda m, _k, s=suffix: heard[s].append(m))
        wheels = node.publisher("cmd/wheels")
        # a long deadman: only the exit path can stop these wheels
        bridge = procs.service("bridge", "--port", emu.path, "--deadman", "30")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and emu.robot.left_speed == 0:
            if heard["sensors/proximity"]:
                wheels.publish(WheelCommand(header=UNSTAMPED, left=0.1, right=0.1))
            node.poll(0.05)
        assert emu.robot.left_speed > 0, procs.errors("bridge")
        assert heard["sensors/proximity"][-1].values == [11, 22, 33, 44, 55, 66, 77, 88]
        sent = time.monotonic()
        bridge.send_signal(signal.SIGTERM)
        assert bridge.wait(timeout=5) == 0
        assert time.monotonic() - sent < 2.0
        end = time.monotonic() + 2
        while time.monotonic() < end and not any(
            m.state == "stopped" for m in heard["bridge/status"]
        ):
            node.poll(0.05)
    when, value = emu.commands("wheels")[-1]
    assert value == (0.0, 0.0) and when >= sent
    assert emu.robot.left_speed == emu.robot.right_speed == 0.0
    assert heard["bridge/status"][-1].state == "stopped"
    assert "wheels stopped, port closed" in procs.errors("bridge")


def run_bridge(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*BRIDGE, *args], capture_output=True, text=True, timeout=30, cwd=REPO)


def test_probe_prints_versions_and_every_reading(emu) -> None:
    emu.robot.brick_between_fingers = True
    r = run_bridge("--port", emu.path, "--probe")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "bios 5.02, protocol 5.01" in out and "b,5.02,5.01" in out
    assert "version 1, revision 0" in out and "t,1,b,1,0" in out
    assert "raw [11, 22, 33, 44, 55, 66, 77, 88]" in out
    assert "left 0.00000 m, right 0.00000 m   raw h,0,0" in out
    assert "0.00 (0 raised .. 1 lowered)   raw 150" in out
    assert "opening 1.00 (0 closed .. 1 open)   raw 255" in out
    assert "nothing   raw 20" in out  # the arm is up: the barrier sees no brick yet
    assert [k for k, _, _ in emu.log] == []  # a probe only reads: nothing moved


def test_probe_reports_a_missing_port_and_a_silent_robot(emu, tmp_path) -> None:
    r = run_bridge("--port", str(tmp_path / "ttyNothing"), "--probe")
    assert r.returncode == 1
    assert "cannot open" in r.stderr and "ttyNothing" in r.stderr
    emu.muted = True
    out, err = io.StringIO(), io.StringIO()
    assert probe(emu.path, timeout_s=0.2, out=out, err=err) == 1
    assert "does not answer" in err.getvalue() and "--baud" in err.getvalue()


def test_probe_without_a_gripper_turret_still_reads_the_base(emu) -> None:
    without_turret(emu)
    out = io.StringIO()
    assert probe(emu.path, out=out, err=io.StringIO()) == 0
    assert "no gripper turret answering" in out.getvalue()
    assert "raw [11, 22, 33, 44, 55, 66, 77, 88]" in out.getvalue()


def test_nad_bridge_probe_subcommand(emu, capsys) -> None:
    assert run_command(cli.register, ["bridge", "probe", "--port", emu.path]) == 0
    assert "bios 5.02" in capsys.readouterr().out
