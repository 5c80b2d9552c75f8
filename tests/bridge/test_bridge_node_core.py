"""The bridge node's pure parts: commands and deadman, link supervision, odometry, readings."""

from __future__ import annotations

import math

import pytest

from nad.services.bridge.command_tracker import CommandTracker
from nad.services.bridge.link_health import LinkHealth
from nad.services.bridge.loop import LoopSettings
from nad.services.bridge.odometry import WHEEL_BASE, EncoderOdometry
from nad.services.bridge.protocol import errors as perr
from nad.services.bridge.protocol import replies as ans
from nad.services.bridge.protocol import requests as cmd
from nad.services.bridge.protocol import units
from nad.services.bridge.readings import POLL_REQUESTS, collect, misaligned, refusals

# --- commands and deadman ------------------------------------------------------------------------


def confirm_all(tracker: CommandTracker) -> list[cmd.Request]:
    requests = tracker.pending()
    for request in requests:
        tracker.confirm(request)
    return requests


def test_a_fresh_connection_stops_the_wheels_first() -> None:
    tracker = CommandTracker()
    assert confirm_all(tracker) == [cmd.SetSpeed(0, 0)]
    assert tracker.pending() == []


def test_every_wheel_command_is_forwarded_in_d_units() -> None:
    tracker = CommandTracker()
    confirm_all(tracker)
    tracker.on_wheels(0.08, -0.2, now=1.0)
    assert confirm_all(tracker) == [cmd.SetSpeed(10, -25)]
    tracker.on_wheels(0.08, -0.2, now=1.05)  # same value again: still written (refresh)
    assert tracker.pending() == [cmd.SetSpeed(10, -25)]
    tracker.on_wheels(0.08, -0.2, now=1.06)
    tracker.on_wheels(5.0, -math.inf, now=1.07)  # two before a round: only the newest, saturated
    assert tracker.pending() == [cmd.SetSpeed(127, -127)]
    with pytest.raises(ValueError):
        tracker.on_wheels(math.nan, 0.0, now=1.1)


def test_arm_is_written_only_when_its_position_changes_by_a_unit() -> None:
    tracker = CommandTracker()
    confirm_all(tracker)
    tracker.on_arm(1.0)
    assert confirm_all(tracker) == [cmd.SetArm(units.ARM_DOWN_POSITION)]
    tracker.on_arm(0.999)  # rounds to the same 8-bit position
    assert tracker.pending() == []
    tracker.on_arm(0.99)
    assert confirm_all(tracker) == [cmd.SetArm(units.arm_position_from_fraction(0.99))]
    assert units.arm_position_from_fraction(0.99) == units.ARM_DOWN_POSITION - 1


def test_gripper_is_written_on_change_and_hold_sends_nothing() -> None:
    tracker = CommandTracker()
    confirm_all(tracker)
    tracker.on_gripper("hold")
    assert tracker.pending() == []
    tracker.on_gripper("close")
    assert confirm_all(tracker) == [cmd.SetGripper(close=True)]
    tracker.on_gripper("close")
    tracker.on_gripper("hold")
    assert tracker.pending() == []
    tracker.on_gripper("open")
    assert confirm_all(tracker) == [cmd.SetGripper(close=False)]
    with pytest.raises(ValueError, match="not one of open, close, hold"):
        tracker.on_gripper("squeeze")


def test_unacknowledged_commands_are_written_again() -> None:
    tracker = CommandTracker()
    tracker.on_arm(0.5)
    tracker.on_gripper("close")
    first = tracker.pending()
    assert cmd.SetArm(units.arm_position_from_fraction(0.5)) in first
    # nothing confirmed (the exchange timed out): the stop, arm and fingers are all still pending
    assert tracker.pending() == first
    assert len(first) == 3


def test_reconnect_writes_the_whole_state_again() -> None:
    tracker = CommandTracker()
    tracker.on_wheels(0.1, 0.1, now=0.0)
    tracker.on_arm(1.0)
    tracker.on_gripper("close")
    confirm_all(tracker)
    tracker.forget_robot_state()
    assert tracker.pending() == [
        cmd.SetSpeed(13, 13),
        cmd.SetArm(units.ARM_DOWN_POSITION),
        cmd.SetGripper(close=True),
    ]


def test_deadman_stops_once_per_lapse() -> None:
    tracker = CommandTracker(deadman_s=0.2)
    confirm_all(tracker)
    assert tracker.deadman_due() is None  # no command yet: nothing to stop
    tracker.on_wheels(0.1, 0.1, now=10.0)
    confirm_all(tracker)
    assert tracker.deadman_due() == pytest.approx(10.2)
    assert not tracker.check_deadman(10.19)
    assert tracker.check_deadman(10.2)
    assert tracker.pending() == [cmd.SetSpeed(0, 0)]
    assert not tracker.check_deadman(11.0)  # once
    assert tracker.deadman_due() is None
    tracker.on_wheels(0.1, 0.1, now=12.0)  # commands again: driving again, deadman re-armed
    assert tracker.pending() == [cmd.SetSpeed(13, 13)]
    assert tracker.deadman_due() == pytest.approx(12.2)
    assert tracker.deadman_stops == 1


def test_deadman_stop_is_sent_even_if_zero_was_acknowledged() -> None:
    tracker = CommandTracker(deadman_s=0.5)
    tracker.on_wheels(0.0, 0.0, now=0.0)
    confirm_all(tracker)
    assert tracker.check_deadman(0.5)
    assert tracker.pending() == [cmd.SetSpeed(0, 0)]


# --- link supervision ----------------------------------------------------------------------------


def test_states_change_once_however_many_polls_fail() -> None:
    sup = LinkHealth(max_failures=3)
    change = sup.succeeded()
    assert (change.old, change.new) == ("connecting", "ok")
    assert sup.succeeded() is None
    change, close = sup.failed(1.0, "timeout", "robot not answering")
    assert (change.new, change.reason, close) == ("degraded", "robot not answering", False)
    assert sup.failed(1.2, "error", "garbled") == (None, False)
    change, close = sup.failed(1.4, "timeout", "robot not answering")
    assert change.new == "disconnected" and close
    assert sup.retry_at == pytest.approx(1.5)
    assert (sup.timeouts, sup.errors, sup.failures) == (2, 1, 3)
    assert sup.message == "robot not answering"  # the first reason of the state


def test_backoff_doubles_to_the_cap_and_resets_on_success() -> None:
    sup = LinkHealth(backoff_initial=0.1, backoff_max=2.0)
    sup.opened()
    waits = []
    now = 0.0
    for _ in range(7):
        change, close = sup.failed(now, "closed", "gone")
        assert close
        waits.append(round(sup.retry_at - now, 6))
        assert not sup.may_open(now) and sup.may_open(sup.retry_at)
        now = sup.retry_at
        assert sup.opened()  # a reopen
    assert waits == [0.1, 0.2, 0.4, 0.8, 1.6, 2.0, 2.0]
    assert sup.reconnects == 7
    assert sup.succeeded().new == "ok"
    sup.failed(now, "closed", "gone again")
    assert sup.retry_at - now == pytest.approx(0.1)


def test_a_failure_right_after_a_reopen_gives_up_at_once() -> None:
    sup = LinkHealth(max_failures=3)
    assert sup.open_failed(0.0, "no such device").new == "disconnected"
    sup.opened()
    assert sup.failed(0.2, "timeout", "silent") == (None, True)  # still down, port closed again


def test_refusals_degrade_without_closing_and_stopped_is_final() -> None:
    sup = LinkHealth()
    assert sup.refused(2, "robot refused T,1,H").new == "degraded"
    assert sup.errors == 2 and sup.failures == 0
    assert sup.stopped().new == "stopped"
    assert sup.succeeded() is None and sup.state == "stopped"
    assert not sup.may_open(1e9)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"rate_hz": 0}, "rate_hz"),
        ({"deadman_s": -1}, "deadman_s"),
        ({"deadman_s": 0.0}, "deadman_s"),
        ({"status_period_s": math.inf}, "status_period_s"),
        ({"backoff_initial_s": 0.0}, "backoff_initial_s"),
        ({"timeout_s": math.nan}, "timeout_s"),
        ({"max_failures": 0}, "max_failures"),
        ({"backoff_max_s": 0.01}, "backoff_max_s"),
    ],
)
def test_loop_settings_name_the_bad_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        LoopSettings(**kwargs)


# --- odometry ------------------------------------------------------------------------------------


def test_straight_travel_and_velocity() -> None:
    odo = EncoderOdometry()
    assert odo.update(1000, 1000, now=5.0).left == 0.0  # the first reading is the origin
    f = odo.update(1000 + 1250, 1000 + 1250, now=5.5)  # 0.1 m in 0.5 s
    assert (f.left, f.right, f.x, f.y, f.theta) == pytest.approx((0.1, 0.1, 0.1, 0.0, 0.0))
    assert (f.v, f.omega) == pytest.approx((0.2, 0.0))


def test_turn_on_the_spot() -> None:
    odo = EncoderOdometry()
    odo.update(0, 0, now=0.0)
    quarter = units.pulses_from_m(math.pi / 2 * WHEEL_BASE / 2)
    for i in range(1, 11):  # in ten polls
        f = odo.update(-quarter * i // 10, quarter * i // 10, now=i * 0.05)
    assert f.theta == pytest.approx(math.pi / 2, abs=1e-3)
    assert (f.x, f.y) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert f.omega > 0 and f.v == pytest.approx(0.0)


def test_quarter_circle_arc_matches_geometry() -> None:
    """Left wheel on radius R - b/2, right on R + b/2: ends at (R, R) after a quarter turn."""
    radius, n = 0.2, 200
    odo = EncoderOdometry()
    odo.update(0, 0, now=0.0)
    for i in range(1, n + 1):
        arc = math.pi / 2 * i / n
        f = odo.update(
            units.pulses_from_m(arc * (radius - WHEEL_BASE / 2)),
            units.pulses_from_m(arc * (radius + WHEEL_BASE / 2)),
            now=i * 0.05,
        )
    # one pulse of wheel difference is 1.5e-3 rad: the tolerance of whole-pulse encoders
    assert (f.x, f.y, f.theta) == pytest.approx((radius, radius, math.pi / 2), abs=2e-3)


def test_counter_wrap_is_a_small_step() -> None:
    odo = EncoderOdometry()
    odo.update(2**31 - 10, -(2**31) + 10, now=0.0)
    f = odo.update(-(2**31) + 15, 2**31 - 15, now=0.1)  # +25 and -25 pulses across the wrap
    assert (f.left, f.right) == pytest.approx((25 * 0.08e-3, -25 * 0.08e-3))
    assert odo.discontinuities == 0


def test_an_impossible_jump_rebases_instead_of_teleporting() -> None:
    odo = EncoderOdometry()
    odo.update(0, 0, now=0.0)
    odo.update(500, 500, now=0.1)
    f = odo.update(-400_000, 7, now=0.2)  # the robot was reset / swapped
    assert odo.discontinuities == 1
    assert f.x == pytest.approx(0.04) and f.left == pytest.approx(0.04)
    f = odo.update(-400_000 + 125, 7 + 125, now=0.3)  # counting on from the new baseline
    assert f.left == pytest.approx(0.05) and f.x == pytest.approx(0.05)


# --- readings ------------------------------------------------------------------------------------


def test_poll_readings_to_si_fields() -> None:
    results = [
        ans.SpeedAck(),
        ans.ProximityReading((1, 2, 3, 4, 5, 6, 7, 1023)),
        ans.EncoderReading(1, 2),
        ans.ArmPosition(units.ARM_DOWN_POSITION),
        ans.GripperPosition(153),
        ans.ObjectSensor(200),
    ]
    readings = collect(results)
    proximity, gripper = readings.proximity_message(), readings.gripper_message()
    assert (proximity.values, proximity.angles) == (
        [1, 2, 3, 4, 5, 6, 7, 1023],
        list(units.IR_ANGLES_RAD),
    )
    assert (gripper.arm, gripper.opening, gripper.object_present) == (1.0, pytest.approx(0.6), True)
    assert not misaligned(results) and refusals(results) == []
    assert [type(r).REPLY for r in POLL_REQUESTS][:2] == [ans.ProximityReading, ans.EncoderReading]


def test_refused_and_garbled_results_are_told_apart() -> None:
    refused = perr.ProtocolErrorReply("no turret", cmd.ReadArm())
    results = [ans.ProximityReading((0,) * 8), ans.EncoderReading(0, 0), refused]
    assert refusals(results) == [refused] and not misaligned(results)
    assert collect(results).gripper_message() is None
    assert misaligned([perr.MissingReply("lost", cmd.ReadProximity()), ans.ArmPosition(3)])
    assert misaligned([perr.WrongFieldCount("n,1", "8", 1)])
    assert refusals([perr.MissingReply("lost", cmd.ReadProximity())]) == []
