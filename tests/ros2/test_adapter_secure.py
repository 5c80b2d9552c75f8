"""cmd_vel through ``nad-ros2`` obeys the bus's access control like any other writer: on a secure
bus the adapter (user ``ros2``) mirrors the bus to the ROS 2 side (user ``ros2-bridge``, as
zenoh-bridge-ros2dds would log in), converts its cmd_vel, and its wheel commands reach the
simulator only where ``nad secure-bus --grant ros2=cmd/wheels`` allowed them."""

from __future__ import annotations

import re
import signal
import time

import pytest
import zenoh
from rosbags.typesys import Stores, get_typestore

from nad.bus_schemas import UNSTAMPED, Odometry
from nad.services.runtime import BusSettings, Node
from tests.helpers.secure_bus import secure_router

JAZZY = get_typestore(Stores.ROS2_JAZZY)


def _twist_cdr(v: float, w: float) -> bytes:
    v3 = JAZZY.types["geometry_msgs/msg/Vector3"]
    tw = JAZZY.types["geometry_msgs/msg/Twist"](
        linear=v3(x=v, y=0.0, z=0.0), angular=v3(x=0.0, y=0.0, z=w)
    )
    return bytes(JAZZY.serialize_cdr(tw, "geometry_msgs/msg/Twist"))


def _node(name: str, config) -> Node:
    settings = BusSettings.from_env(env={}, zenoh_config_file=str(config), connect_timeout_s=5.0)
    return Node(name, settings=settings, alive=False, bus_log=False)


def _drive(tmp_path, grants: dict[str, list[str]] | None) -> tuple[list, int, list]:
    """A secure bus (with ``grants``), the adapter as ``ros2``, cmd_vel and the mirror as
    ``ros2-bridge``: (commands the simulator received, cmd_vel the adapter converted, odometry
    the bridge's side heard)."""
    with secure_router(tmp_path, grants) as (folder, _port, group):
        adapter = group.service(
            "ros2",
            "--accept-cmd-vel",
            "--zenoh-config",
            str(folder / "ros2.json5"),
        )
        received, mirrored = [], []
        sim, bridge = (
            _node("sim", folder / "sim.json5"),
            _node("ros2-bridge", folder / "ros2-bridge.json5"),
        )
        try:
            sim.open().subscribe("cmd/wheels", lambda m, _k: received.append(m))
            bridge.open().session.declare_subscriber("khepera/odom", lambda s: mirrored.append(s))
            assert not sim.wait_for(["ros2"], 20), group.errors("ros2")
            odometry = sim.publisher("sensors/odometry")
            deadline = time.monotonic() + (10 if grants else 2)
            while not (received and mirrored) and time.monotonic() < deadline:
                bridge.session.put(
                    "khepera/cmd_vel", _twist_cdr(0.1, 0.0), encoding=zenoh.Encoding.APPLICATION_CDR
                )
                odometry.publish(
                    Odometry(header=UNSTAMPED, left=0, right=0, x=0.5, y=0, theta=0, v=0, omega=0)
                )
                sim.poll(0.1)
            sim.poll(0.2)
        finally:
            bridge.close()
            sim.close()
            adapter.send_signal(signal.SIGTERM)
            adapter.wait(timeout=10)
        log = group.errors("ros2")
    converted = re.search(r"ros2 mirror .*cmd_vel=(\d+)", log)
    assert converted, log
    return received, int(converted.group(1)), mirrored


def test_the_adapter_drives_only_where_the_bus_grants_it(tmp_path):
    received, converted, mirrored = _drive(tmp_path / "plain", None)
    assert converted > 0 and received == []  # converted and published, dropped at the router
    assert mirrored, "the bridge's side never heard the mirrored odometry"
    received, converted, _ = _drive(tmp_path / "granted", {"ros2": ["cmd/wheels"]})
    assert converted > 0 and received and received[0].header.source == "ros2"
    assert received[0].left == pytest.approx(0.1) and received[0].right == pytest.approx(0.1)
