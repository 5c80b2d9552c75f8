"""The firmware emulator answers like the robot: scripted sessions, every command, errors."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nad.services.bridge.emulator.fake_robot import KinematicRobot
from nad.services.bridge.emulator.firmware import POSITION_MODE, SPEED_MODE, FirmwareEmulator
from nad.services.bridge.protocol import connection as proto
from nad.services.bridge.protocol import requests as cmd
from nad.services.bridge.protocol import units

# deterministic (CI reproducible) and leaves no example database behind
FUZZ = settings(derandomize=True, database=None, deadline=None)


@pytest.fixture
def robot() -> KinematicRobot:
    return KinematicRobot(proximity_values=[10, 20, 300, 1023, 2000, -4, 50, 60])


@pytest.fixture
def emu(robot: KinematicRobot) -> FirmwareEmulator:
    return FirmwareEmulator(robot)


def ask(emu: FirmwareEmulator, command: str) -> str:
    reply = emu.receive(command.encode() + b"\n")
    assert reply.endswith(b"\r\n") and reply.count(b"\r\n") == 1
    return reply[:-2].decode()


def test_scripted_session_like_the_real_robot(emu: FirmwareEmulator, robot: KinematicRobot) -> None:
    assert ask(emu, "B") == "b,5.02,5.01"
    assert ask(emu, "G,0,0") == "g"
    assert ask(emu, "D,10,-10") == "d"
    assert (robot.left_speed, robot.right_speed) == pytest.approx((0.08, -0.08))
    robot.advance(0.5)  # 10 pulses/10 ms for 0.5 s = 500 pulses
    assert ask(emu, "H") == "h,500,-500"
    assert ask(emu, "E") == "e,10,-10"
    assert ask(emu, "D,0,0") == "d"
    robot.advance(1.0)
    assert ask(emu, "H") == "h,500,-500"  # stopped
    assert ask(emu, "N") == "n,10,20,300,1023,1023,0,50,60"  # model values clamped to 10 bits
    assert ask(emu, "O") == "o," + ",".join([str(units.AMBIENT_DARK)] * 8)
    # gripper turret: lower the arm, see the brick, close on it
    assert ask(emu, "T,1,B") == "t,1,b,1,0"
    assert ask(emu, "T,1,H,1") == "t,1,h,150"  # arm up
    assert ask(emu, "T,1,E,245") == "t,1,e"
    robot.advance(1.0)
    assert ask(emu, "T,1,H,1") == "t,1,h,245"
    assert ask(emu, "T,1,H,0") == "t,1,h,255"  # fully open
    assert ask(emu, "T,1,G") == f"t,1,g,{units.OBJECT_SENSOR_ABSENT}"
    robot.brick_between_fingers = True
    assert ask(emu, "T,1,G") == f"t,1,g,{units.OBJECT_SENSOR_PRESENT}"
    assert ask(emu, "T,1,F") == "t,1,f,0"  # not holding yet
    assert ask(emu, "T,1,D,1") == "t,1,d"
    robot.advance(1.0)
    held = int(ask(emu, "T,1,H,0").split(",")[3])
    assert units.opening_from_finger_reading(held) == pytest.approx(0.6, abs=0.01)
    assert ask(emu, "T,1,F") == f"t,1,f,{units.RESISTIVITY_HOLDING}"
    assert ask(emu, "T,1,E,150") == "t,1,e"
    robot.advance(1.0)
    assert ask(emu, "T,1,H,1") == "t,1,h,150"
    assert ask(emu, "T,1,J") == "t,1,j,0"
    assert emu.state.errors == 0


def test_closing_on_nothing_closes_fully(emu: FirmwareEmulator, robot: KinematicRobot) -> None:
    ask(emu, "T,1,D,1")
    robot.advance(1.0)
    assert ask(emu, "T,1,H,0") == "t,1,h,0"
    assert ask(emu, "T,1,F") == "t,1,f,0"
    ask(emu, "T,1,D,0")
    robot.advance(1.0)
    assert ask(emu, "T,1,H,0") == "t,1,h,255"


@pytest.mark.parametrize(
    "command",
    ["D", "D,1", "D,1,2,3", "D,a,1", "D,1.5,1", "D,+1,1", "D,,", "Dx", "D 1,1", "L,2,1", "L,0,3",
     "G,1", "A,1,2", "F,1,2,3,4", "J,1,2,3", "J,-1,2,3,4", "B,1", "H,0", "N,1", "K,1", "E,1",
     "C,99999999,0", "T", "T,1", "T,2,B", "T,x,B", "T,1,Z", "T,1,D", "T,1,D,2", "T,1,E,256",
     "T,1,E,-1", "T,1,H", "T,1,H,2", "T,1,G,1", "T,1,b"],
)  # fmt: skip
def test_bad_arguments_give_protocol_error(emu: FirmwareEmulator, command: str) -> None:
    assert ask(emu, command) == "z,Protocol error"
    assert emu.state.errors == 1


@pytest.mark.parametrize("command", ["Q", "d,1,1", "list", "restart", "#"])
def test_unknown_commands(emu: FirmwareEmulator, command: str) -> None:
    assert ask(emu, command) == "Command not found"


def test_analog_inputs_and_extension_bus_bytes(robot: KinematicRobot) -> None:
    emu = FirmwareEmulator(robot, analog=lambda: [0, 512, 1023, 2000, -3, 7])
    assert [ask(emu, f"I,{c}") for c in range(6)] == [
        "i,0",
        "i,512",
        "i,1023",
        "i,1023",
        "i,0",
        "i,7",
    ]
    assert ask(FirmwareEmulator(robot), "I,5") == "i,0"  # nothing wired to the free inputs
    assert ask(emu, "R,3") == "r,0"
    assert ask(emu, "W,3,201") == "w"
    assert ask(emu, "R,3") == "r,201" and ask(emu, "R,4") == "r,0"
    assert ask(emu, "W,63,0") == "w" and ask(emu, "R,63") == "r,0"
    for bad in (
        "I",
        "I,6",
        "I,-1",
        "I,1,2",
        "R",
        "R,64",
        "R,-1",
        "W,1",
        "W,64,1",
        "W,1,256",
        "W,1,-1",
    ):
        assert ask(emu, bad) == "z,Protocol error", bad
    assert emu.state.errors == 11


def test_line_ends_partial_lines_and_blank_lines(emu: FirmwareEmulator) -> None:
    assert emu.receive(b"\r\n\n\r") == b""  # blank lines are ignored
    assert emu.receive(b"D,1,1\rE\r\nT,1,H") == b"d\r\ne,1,1\r\n"
    assert emu.receive(b",1") == b""
    assert emu.receive(b"\n") == b"t,1,h,150\r\n"


def test_back_to_back_commands_keep_order(emu: FirmwareEmulator) -> None:
    out = emu.receive(b"D,5,6\nE\nZ\nT,1,H,1\nD,1\nN\n")
    lines = out.decode().split("\r\n")
    assert lines[:-1] == [
        "d",
        "e,5,6",
        "Command not found",
        "t,1,h,150",
        "z,Protocol error",
        "n,10,20,300,1023,1023,0,50,60",
    ]


def test_overlong_line_answers_one_protocol_error(emu: FirmwareEmulator) -> None:
    assert emu.receive(b"D," + b"1" * 500) == b"z,Protocol error\r\n"
    assert emu.receive(b"1" * 500 + b"\nE\n") == b"e,0,0\r\n"


def test_speed_saturates_and_pwm_drives(emu: FirmwareEmulator, robot: KinematicRobot) -> None:
    ask(emu, "D,500,-500")
    assert ask(emu, "E") == "e,127,-127"
    assert robot.left_speed == pytest.approx(units.MAX_WHEEL_SPEED_MPS)
    assert ask(emu, "P,255,-128") == "p"
    assert robot.left_speed == pytest.approx(units.MAX_WHEEL_SPEED_MPS)
    assert robot.right_speed == pytest.approx(-128 / 255 * units.MAX_WHEEL_SPEED_MPS)


def test_counters_set_then_count_from_there(emu: FirmwareEmulator, robot: KinematicRobot) -> None:
    ask(emu, "D,20,20")
    robot.advance(0.1)
    assert ask(emu, "H") == "h,200,200"
    ask(emu, "G,1000,-5")
    assert ask(emu, "H") == "h,1000,-5"
    robot.advance(0.1)
    assert ask(emu, "H") == "h,1200,195"


def test_position_control_reaches_targets(emu: FirmwareEmulator, robot: KinematicRobot) -> None:
    ask(emu, "J,30,64,10,64")
    ask(emu, "G,0,0")
    assert ask(emu, "C,600,-300") == "c"
    assert emu.state.mode == POSITION_MODE
    assert emu.state.speed_units == (30, -10)  # starts at the profile speed at once
    status = ask(emu, "K").split(",")
    assert status[1:4] == ["0", "1", "600"] and status[4:7] == ["0", "1", "-300"]
    for _ in range(400):
        robot.advance(0.01)
        emu.tick()
    left, right = map(int, ask(emu, "H").split(",")[1:])
    assert abs(left - 600) <= 2 and abs(right + 300) <= 2
    status = ask(emu, "K").split(",")
    assert status[1] == "1" and status[4] == "1"  # target reached
    assert ask(emu, "E") == "e,0,0"
    ask(emu, "D,3,3")
    assert emu.state.mode == SPEED_MODE
    assert ask(emu, "K") == "k,1,0,0,1,0,0"


def test_leds_and_gains(emu: FirmwareEmulator) -> None:
    ask(emu, "L,1,1")
    assert emu.state.leds == [False, True]
    ask(emu, "L,1,2")
    ask(emu, "L,0,2")
    assert emu.state.leds == [True, False]
    ask(emu, "A,1,2,3")
    ask(emu, "F,4,5,6")
    assert emu.state.speed_pid == (1, 2, 3) and emu.state.position_pid == (4, 5, 6)


def test_counter_wraps_at_32_bits(robot: KinematicRobot) -> None:
    emu = FirmwareEmulator(robot)
    ask(emu, f"G,{2**31 - 1},0")
    ask(emu, "D,1,0")
    robot.advance(0.01)
    assert ask(emu, "H") == f"h,{-(2**31)},0"


EVERY_REQUEST = [
    cmd.SetSpeedPID(3800, 800, 100),
    cmd.ReadVersion(),
    cmd.SetPosition(100, 100),
    cmd.SetSpeed(1, 2),
    cmd.ReadSpeed(),
    cmd.SetPositionPID(3000, 20, 4000),
    cmd.SetCounters(0, 0),
    cmd.ResetEncoders(),
    cmd.ReadEncoders(),
    cmd.SetProfile(),
    cmd.ReadMotionStatus(),
    cmd.SetLed(0, 1),
    cmd.ReadProximity(),
    cmd.ReadAmbient(),
    cmd.SetPwm(10, 10),
    cmd.GripperVersion(),
    cmd.SetGripper(close=True),
    cmd.SetArm(200),
    cmd.ReadResistivity(),
    cmd.ReadObjectSensor(),
    cmd.ReadGripper(),
    cmd.ReadArm(),
    cmd.ReadGripperJumpers(),
]


def test_every_client_request_parses_from_the_emulator(emu: FirmwareEmulator) -> None:
    conn = proto.Connection()
    for request_ in EVERY_REQUEST:
        conn.feed(emu.receive(conn.send(request_)))
        event = conn.next_event()
        assert isinstance(event, request_.REPLY), (request_, event)
    assert conn.idle


requests_strategy = (
    st.sampled_from(
        [
            cmd.ReadEncoders(),
            cmd.ReadSpeed(),
            cmd.ReadProximity(),
            cmd.ReadMotionStatus(),
            cmd.ReadArm(),
            cmd.ReadGripper(),
            cmd.ReadObjectSensor(),
        ]
    )
    | st.builds(cmd.SetSpeed, st.integers(-127, 127), st.integers(-127, 127))
    | st.builds(cmd.SetArm, st.integers(0, 255))
    | st.builds(cmd.SetGripper, st.booleans())
    | st.builds(cmd.SetPosition, st.integers(-5000, 5000), st.integers(-5000, 5000))
)


@settings(FUZZ, max_examples=100)
@given(
    requests=st.lists(requests_strategy, min_size=1, max_size=10),
    terminator=st.sampled_from([b"\n", b"\r", b"\r\n"]),
)
def test_pipelined_session_round_trips(requests, terminator) -> None:
    robot = KinematicRobot()
    emu = FirmwareEmulator(robot)
    conn = proto.Connection(terminator=terminator)
    wire = b"".join(conn.send(r) for r in requests)
    conn.feed(emu.receive(wire))
    events = []
    while (event := conn.next_event()) is not proto.NEED_DATA:
        events.append(event)
    assert [type(e) for e in events] == [r.REPLY for r in requests]


@settings(FUZZ, max_examples=200)
@given(st.binary(max_size=200))
def test_fuzz_emulator_never_crashes(data: bytes) -> None:
    emu = FirmwareEmulator(KinematicRobot())
    out = emu.receive(data)
    assert out == b"" or out.endswith(b"\r\n")
    assert out.count(b"\r\n") <= data.count(b"\n") + data.count(b"\r") + 1


def test_nan_from_the_robot_is_refused_not_fatal(robot: KinematicRobot) -> None:
    emu = FirmwareEmulator(robot)
    robot.finger_opening = float("nan")
    assert ask(emu, "T,1,H,0") == "z,Protocol error"
    assert ask(emu, "T,1,H,1") == "t,1,h,150"
