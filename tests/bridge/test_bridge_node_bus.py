"""The bridge node on the bus against an emulated Khepera on a pty: readings, commands, deadman,
and the faults of a real line (silence, a vanished device, noise). The bridge runs in this
process (its node loop in a thread), so the emulated robot's side can be inspected directly."""

from __future__ import annotations

import contextlib
import logging
import random
import statistics
import threading
import time
from collections import defaultdict
from collections.abc import Callable, Iterator

import pytest

from nad.bus_schemas import UNSTAMPED, ArmCommand, GripperCommand, WheelCommand
from nad.services.bridge.emulator.emulation import EmulatedKhepera
from nad.services.bridge.emulator.fake_robot import KinematicRobot
from nad.services.bridge.node import add_arguments, build
from nad.services.bridge.odometry import WHEEL_BASE
from nad.services.bridge.protocol import units
from nad.services.runtime import Node
from nad.services.runtime.service import make_parser

PROXIMITY = [100, 200, 300, 400, 500, 600, 700, 800]
LISTENED = ("sensors/proximity", "sensors/odometry", "sensors/gripper", "bridge/status")


@pytest.fixture
def emu(tmp_path) -> Iterator[EmulatedKhepera]:
    robot = KinematicRobot(proximity_values=list(PROXIMITY))
    with EmulatedKhepera(robot, link_path=str(tmp_path / "khepera")) as emulated:
        yield emulated


@contextlib.contextmanager
def running_bridge(port: str, *options: str) -> Iterator[Node]:
    parser = make_parser("nad-bridge", "", time=False)
    add_arguments(parser)
    args = parser.parse_args(["--port", port, *options])
    node = Node("bridge").open()  # the bus fixture points it at the test's router
    cleanup = None
    thread = threading.Thread(target=node.run, name="bridge-node", daemon=True)
    try:
        cleanup = build(node, args)
        thread.start()
        yield node
    finally:
        node.stop()
        if thread.is_alive():
            thread.join(5)
        if cleanup is not None:
            cleanup()
        node.close()


class Listener:
    """The rest of the system: hears the bridge's topics, sends it commands."""

    def __init__(self) -> None:
        self.node = Node("listener", alive=False).open()
        self.msgs: dict[str, list] = defaultdict(list)
        for suffix in LISTENED:
            self.node.subscribe(suffix, lambda msg, _key, s=suffix: self.msgs[s].append(msg))
        self.cmd = {s: self.node.publisher(s) for s in ("cmd/wheels", "cmd/arm", "cmd/gripper")}

    def close(self) -> None:
        self.node.close()

    def wait(
        self,
        done: Callable[[], bool],
        timeout_s: float = 10.0,
        every: Callable[[], None] | None = None,
    ) -> bool:
        """Dispatch (calling ``every`` each 50 ms) until ``done()`` or the timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if every is not None:
                every()
            self.node.poll(0.05)
            if done():
                return True
        return done()

    def last(self, suffix: str):
        return self.msgs[suffix][-1] if self.msgs[suffix] else None

    def states(self) -> list[str]:
        return [m.state for m in self.msgs["bridge/status"]]

    def wheels(self, left: float, right: float) -> Callable[[], None]:
        return lambda: self.cmd["cmd/wheels"].publish(
            WheelCommand(header=UNSTAMPED, left=left, right=right)
        )

    def ready(self) -> bool:
        return all(self.msgs[s] for s in LISTENED) and self.last("bridge/status").state == "ok"


@pytest.fixture
def listener(bus) -> Iterator[Listener]:
    lst = Listener()
    yield lst
    lst.close()


def settle_odometry(listener: Listener, robot: KinematicRobot):
    """Wait until the wheels stand still and the published odometry has caught up with them."""

    def caught_up() -> bool:
        last = listener.last("sensors/odometry")
        left, right = robot.encoder_pulses()
        return (
            last is not None
            and robot.left_speed == robot.right_speed == 0
            and (
                last.left == pytest.approx(units.m_from_pulses(left), abs=1e-12)
                and last.right == pytest.approx(units.m_from_pulses(right), abs=1e-12)
            )
        )

    assert listener.wait(caught_up, every=listener.wheels(0.0, 0.0))
    return listener.last("sensors/odometry")


def test_readings_are_published_in_si_and_commands_move_the_robot(listener, emu) -> None:
    robot = emu.robot
    with running_bridge(emu.path):
        assert listener.wait(listener.ready)
        prox = listener.last("sensors/proximity")
        assert prox.values == PROXIMITY and prox.header.source == "bridge"
        assert prox.angles == pytest.approx([0.5 * 3.141592653589793, 0.7853981633974483,
                                             0.17453292519943295, -0.17453292519943295,
                                             -0.7853981633974483, -1.5707963267948966,
                                             -3.141592653589793, 3.141592653589793])  # fmt: skip
        grip = listener.last("sensors/gripper")
        assert (grip.arm, grip.opening, grip.object_present) == (0.0, 1.0, False)

        # straight ahead at 10 speed units (0.08 m/s), then stop
        start = len(listener.msgs["sensors/odometry"])
        assert listener.wait(
            lambda: robot.left_speed == robot.right_speed == pytest.approx(0.08),
            every=listener.wheels(0.08, 0.08),
        )
        listener.wait(lambda: False, timeout_s=0.6, every=listener.wheels(0.08, 0.08))
        moving = [m.v for m in listener.msgs["sensors/odometry"][start:] if m.v > 0.01]
        assert len(moving) >= 5 and statistics.median(moving) == pytest.approx(0.08, abs=0.012)
        straight = settle_odometry(listener, robot)
        assert straight.left > 0.04 and straight.right == pytest.approx(straight.left)
        assert (straight.x, straight.y, straight.theta) == pytest.approx(
            (straight.left, 0.0, 0.0), abs=1e-9
        )

        # turn on the spot to the left, then stop: the pose only turns
        assert listener.wait(lambda: robot.right_speed > 0, every=listener.wheels(-0.04, 0.04))
        listener.wait(lambda: False, timeout_s=0.4, every=listener.wheels(-0.04, 0.04))
        turned = settle_odometry(listener, robot)
        dl, dr = turned.left - straight.left, turned.right - straight.right
        assert dr > 0.01 and dl == pytest.approx(-dr, abs=1e-4)  # within a pulse
        assert turned.theta == pytest.approx((dr - dl) / WHEEL_BASE, abs=1e-9)
        # whole-pulse counters: mid-turn readings may show one pulse of forward travel
        assert (turned.x, turned.y) == pytest.approx((straight.x, straight.y), abs=2e-4)

        # lower the arm: repeated set-points within one unit are written once
        def arm_down() -> None:
            listener.cmd["cmd/arm"].publish(ArmCommand(header=UNSTAMPED, position=1.0))
            listener.cmd["cmd/arm"].publish(ArmCommand(header=UNSTAMPED, position=0.999))

        assert listener.wait(lambda: listener.last("sensors/gripper").arm == 1.0, every=arm_down)
        assert [value for _, value in emu.commands("arm")] == [1.0]

        # a brick between the fingers; close on it: the fingers stop at its width
        robot.brick_between_fingers = True
        assert listener.wait(lambda: listener.last("sensors/gripper").object_present)

        def close() -> None:
            listener.cmd["cmd/gripper"].publish(GripperCommand(header=UNSTAMPED, action="close"))
            listener.cmd["cmd/gripper"].publish(GripperCommand(header=UNSTAMPED, action="hold"))

        assert listener.wait(lambda: listener.last("sensors/gripper").opening < 0.7, every=close)
        assert listener.wait(lambda: False, timeout_s=0.3, every=close) is False
        assert listener.last("sensors/gripper").opening == pytest.approx(
            robot.brick_opening, abs=1 / 255
        )
        assert [value for _, value in emu.commands("gripper")] == [True]


def _driving(emu) -> list[int]:
    """The indices of the wheel commands the robot executed that were not a stop."""
    return [i for i, (_, value) in enumerate(emu.commands("wheels")) if value != (0.0, 0.0)]


def test_deadman_stops_the_wheels_when_commands_stop(listener, emu) -> None:
    deadman, rate = 0.2, 10.0
    with running_bridge(emu.path, "--deadman", str(deadman), "--rate", str(rate)):
        assert listener.wait(listener.ready)
        assert listener.wait(lambda: emu.robot.left_speed > 0, every=listener.wheels(0.1, 0.1))
        # commands keep coming until the robot has executed 8 of them (a fixed 0.6 s window saw
        # only 5 on a starved host), bounded
        assert listener.wait(
            lambda: len(_driving(emu)) >= 8, timeout_s=15.0, every=listener.wheels(0.1, 0.1)
        )
        # the controller falls silent
        assert listener.wait(lambda: emu.robot.left_speed == 0, timeout_s=3.0)
    wheels = emu.commands("wheels")
    driving = _driving(emu)
    assert len(driving) >= 8  # every wheel command was forwarded while they came
    last = driving[-1]
    assert wheels[last + 1][1] == (0.0, 0.0)
    # measured on the robot's side, from the last wheel command it executed
    delay = wheels[last + 1][0] - wheels[last][0]
    assert 0.75 * deadman <= delay <= deadman + 1 / rate, (delay, wheels[last - 3 :])


def test_a_silent_robot_is_reported_once_and_readings_resume(listener, emu, caplog) -> None:
    caplog.set_level(logging.WARNING, logger="bridge")
    robot = emu.robot
    with running_bridge(emu.path, "--timeout", "0.1"):
        assert listener.wait(listener.ready)
        emu.muted = True
        robot.proximity_values = [5] * 8
        assert listener.wait(lambda: "disconnected" in listener.states())
        states = listener.states()
        assert states.index("degraded") < states.index("disconnected")
        published = len(listener.msgs["sensors/proximity"])
        listener.wait(lambda: False, timeout_s=0.8)  # several reconnect attempts, all silent
        assert len(listener.msgs["sensors/proximity"]) == published  # nothing stale published
        down = listener.last("bridge/status")
        assert down.state == "disconnected" and "not answering" in down.message
        assert down.timeouts >= 3

        emu.muted = False
        assert listener.wait(
            lambda: (
                listener.last("bridge/status").state == "ok"
                and listener.last("sensors/proximity").values == [5] * 8
            )
        )
        status = listener.last("bridge/status")
        assert status.reconnects >= 1 and status.timeouts >= down.timeouts
    warnings = [r.getMessage() for r in caplog.records if r.name == "bridge"]
    assert sum("serial link degraded" in w for w in warnings) == 1
    assert sum("serial link down" in w for w in warnings) == 1


def test_a_vanished_device_is_reopened_under_the_same_path(listener, emu) -> None:
    robot = emu.robot
    with running_bridge(emu.path):
        assert listener.wait(listener.ready)
        emu.unplug()
        robot.proximity_values = [7] * 8
        assert listener.wait(lambda: listener.last("bridge/status").state == "disconnected")
        listener.wait(lambda: False, timeout_s=0.4)  # reopen attempts fail: no device yet
        assert listener.last("bridge/status").state == "disconnected"
        emu.plug()
        assert listener.wait(
            lambda: (
                listener.last("bridge/status").state == "ok"
                and listener.last("sensors/proximity").values == [7] * 8
            )
        )
        assert listener.last("bridge/status").reconnects >= 1
        # and it drives again on the new device
        assert listener.wait(lambda: robot.left_speed > 0, every=listener.wheels(0.1, 0.1))


NOISE = [
    b"t,1,h,77\r\n",  # looks like the arm's reply
    b"t,1,g,5\r\n",  # the last poll reply, out of turn
    b"n,1,2,3\r\n",  # a truncated proximity line
    b"h,99999999999,0\r\n",  # an out-of-range counter
    b"d\r\n",  # a stray acknowledgement
    b"\x00\xff\xfe\r",
]


def test_noise_on_the_line_never_becomes_a_reading(listener, emu) -> None:
    rng = random.Random(11)  # fixed noise: reproducible
    with running_bridge(emu.path):
        assert listener.wait(listener.ready)
        for i in range(16):
            noise = NOISE[i % len(NOISE)] if i % 2 else rng.randbytes(rng.randint(1, 40))
            emu.garbage = noise
            listener.wait(lambda: emu.garbage == b"", timeout_s=1.0)
        injected = len(listener.msgs["sensors/proximity"])
        assert listener.wait(
            lambda: (
                len(listener.msgs["sensors/proximity"]) >= injected + 5
                and listener.last("bridge/status").state == "ok"
            )
        )
        assert listener.last("bridge/status").errors > 0
        # still commanding the robot
        assert listener.wait(lambda: emu.robot.left_speed > 0, every=listener.wheels(0.1, 0.1))
    assert all(m.values == PROXIMITY for m in listener.msgs["sensors/proximity"])
    assert all(
        (m.arm, m.opening, m.object_present) == (0.0, 1.0, False)
        for m in listener.msgs["sensors/gripper"]
    )
    assert all(abs(m.left) < 1.0 for m in listener.msgs["sensors/odometry"])
