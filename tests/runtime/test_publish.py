"""Publishing: a core's message goes out with the publisher's header, bytes as if built with it."""

from __future__ import annotations

import pytest
import zenoh

from nad.bus_schemas import UNSTAMPED, GripperState, Header, Odometry, encode, topic
from nad.services.runtime import Node, TimeMode
from nad.services.runtime.local import LocalBus, LocalNode, LocalPublisher
from nad.services.runtime.publisher import stamped


def test_stamping_gives_the_bytes_of_a_message_built_with_its_header():
    header = Header(stamp=45_000_000, seq=7, source="sim")
    body = dict(left=0.1, right=0.2, x=0.3, y=-0.4, theta=0.5, v=0.6, omega=-0.7)
    sent = stamped(topic("sensors/odometry"), Odometry(header=UNSTAMPED, **body), header)
    assert encode(sent) == encode(Odometry(header=header, **body))


def test_a_type_the_topic_does_not_carry_is_refused():
    grip = GripperState(header=UNSTAMPED, arm=0.0, opening=1.0, object_present=False)
    with pytest.raises(TypeError, match="sensors/odometry carries Odometry, not GripperState"):
        stamped(topic("sensors/odometry"), grip, Header(0, 0, "x"))


def test_the_in_process_publisher_stamps_counts_and_delivers():
    bus = LocalBus()
    got = []
    bus.subscribers["sensors/gripper"].append(lambda msg, key: got.append((msg, key)))
    pub = LocalPublisher(bus, "sensors/gripper", "sim")
    core_msg = GripperState(header=UNSTAMPED, arm=0.5, opening=1.0, object_present=True)
    first, second = pub.publish(core_msg, 100), pub.publish(core_msg, 200)
    assert [m.header for m, _ in got] == [Header(100, 0, "sim"), Header(200, 1, "sim")]
    assert got[0] == (first, "nad/khepera/sensors/gripper") and got[1][0] is second
    assert core_msg.header == UNSTAMPED and bus.get("sensors/gripper", 200) is second


def test_the_in_process_bus_forgets_by_stamp_and_a_node_takes_lags_0_and_1_only():
    bus = LocalBus()
    pub, clock = LocalPublisher(bus, "sensors/gripper", "sim"), LocalPublisher(bus, "clock", "sim")
    grip = GripperState(header=UNSTAMPED, arm=0.5, opening=1.0, object_present=True)
    for stamp in (100, 200, 300):
        pub.publish(grip, stamp)
    bus.forget_before(200)
    assert bus.get("sensors/gripper", 100) is None and bus.get("sensors/gripper", 200) is not None
    assert not bus.by_stamp["clock"] and clock.seq == 0  # a topic with nothing yet
    node = LocalNode(bus, "motion")
    with pytest.raises(ValueError, match="lag must be 0 or 1"):
        node.on_tick({"sensors/gripper": 2}, lambda tick, msgs: None)
    node.on_tick({"sensors/gripper": 1}, lambda tick, msgs: None)
    assert node.tick_inputs == {"sensors/gripper": 1} and "sensors/gripper" in bus.inputs


def test_a_latest_topic_drops_under_congestion_except_in_lockstep(bus):
    """Camera frames may drop on the wall clock (a newer one supersedes them); in lockstep each is
    vision's input for its tick, so the publisher blocks instead."""
    block, drop = zenoh.CongestionControl.BLOCK, zenoh.CongestionControl.DROP
    with Node("sim") as wall, Node("vision", time_mode=TimeMode.LOCKSTEP) as lockstep:
        assert wall.publisher("camera/image")._pub.congestion_control == drop
        assert wall.publisher("camera/image", lossless=True)._pub.congestion_control == block
        assert wall.publisher("sensors/proximity")._pub.congestion_control == block
        assert lockstep.publisher("vision/fields")._pub.congestion_control == block
