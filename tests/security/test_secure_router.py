"""A TLS router with users and access control, on loopback: who gets in, and who may command.

One router (mutual TLS, user/password, the ACL of ``nad secure-bus``) for the whole module; the
certificates are made at test time. The simulator's side is a session logged in as ``sim``
listening on the exact key the simulator takes its wheel commands from.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from nad.bus_schemas import UNSTAMPED, WheelCommand
from nad.services.runtime import BusSettings, Node
from nad.services.runtime.config import bus_open_error
from tests.helpers.procs import ProcessGroup, free_port
from tests.helpers.secure_bus import make_secure_dir, secure_router, start_router


def _wheels(left: float, right: float) -> WheelCommand:
    return WheelCommand(header=UNSTAMPED, left=left, right=right)


@pytest.fixture(scope="module")
def secure(tmp_path_factory):
    """(folder of configs, port) of a running secure router."""
    with secure_router(tmp_path_factory.mktemp("secure")) as (folder, port, _group):
        yield folder, port


def _node(name: str, config: Path, timeout_s: float = 5.0) -> Node:
    settings = BusSettings.from_env(
        env={}, zenoh_config_file=str(config), connect_timeout_s=timeout_s
    )
    return Node(name, settings=settings, alive=False, bus_log=False)


def _variant(folder: Path, user: str, change) -> Path:
    """A copy of ``user``'s config with ``change`` applied to its dict (the file is JSON after
    its comment line)."""
    config = json.loads((folder / f"{user}.json5").read_text().split("\n", 1)[1])
    change(config)
    path = folder / f"{user}-{change.__name__}.json5"
    path.write_text(json.dumps(config))
    return path


def _refused(config: Path) -> str:
    node = _node("intruder", config, timeout_s=1.5)
    with pytest.raises(Exception) as caught:  # noqa: B017 - zenoh raises its own ZError
        node.open()
    node.close()
    return bus_open_error(caught.value, node.settings)


def test_the_right_credentials_get_in_and_only_motion_commands_the_wheels(secure):
    folder, _port = secure
    received: list[float] = []
    heard_by_observer: list[float] = []
    nodes = [_node(n, folder / f"{n}.json5") for n in ("sim", "motion", "observer", "operator")]
    try:
        sim, motion, observer, operator = (n.open() for n in nodes)
        sim.subscribe("cmd/wheels", lambda msg, _key: received.append(msg.left))
        observer.subscribe("cmd/wheels", lambda msg, _key: heard_by_observer.append(msg.left))
        wheels = {n.name: n.publisher("cmd/wheels") for n in (motion, observer, operator)}
        deadline = time.monotonic() + 10
        while not (received and heard_by_observer) and time.monotonic() < deadline:
            wheels["motion"].publish(_wheels(0.1, 0.1), 0)
            for n in (sim, observer):
                n.poll(0.05)
        assert received and heard_by_observer, "motion's commands never came through"
        for _ in range(20):  # an intruding observer, and a logged-in tool that is not motion
            wheels["observer"].publish(_wheels(9.0, 9.0), 0)
            wheels["operator"].publish(_wheels(8.0, 8.0), 0)
        wheels["motion"].publish(_wheels(0.2, 0.2), 0)  # after them on the same router
        deadline = time.monotonic() + 3
        while 0.2 not in received and time.monotonic() < deadline:
            sim.poll(0.05)
        assert 0.2 in received
        assert set(received) == {0.1, 0.2}, "the simulator received a command not from motion"
    finally:
        for n in nodes:
            n.close()


def test_a_client_without_the_certificates_cannot_connect(secure):
    folder, _port = secure

    def no_tls(config):
        del config["transport"]["link"]

    def no_client_certificate(config):
        tls = config["transport"]["link"]["tls"]
        for key in ("enable_mtls", "connect_certificate", "connect_private_key"):
            del tls[key]

    for change in (no_tls, no_client_certificate):
        message = _refused(_variant(folder, "operator", change))
        assert "cannot reach the bus" in message and change.__name__ in message, message
        assert ".rs:" not in message


def test_wrong_credentials_are_refused(secure):
    folder, _port = secure

    def wrong_password(config):
        config["transport"]["auth"]["usrpwd"]["password"] += "x"

    def no_user(config):
        del config["transport"]["auth"]

    for change in (wrong_password, no_user):
        assert "cannot reach the bus" in _refused(_variant(folder, "motion", change))


def test_with_several_robots_each_motion_commands_only_its_own_robot(tmp_path):
    port = free_port()
    folder = tmp_path / "secure"
    make_secure_dir(folder, port, robots=("r1", "r2"))
    group = ProcessGroup(tmp_path)
    received: dict[str, list[float]] = {"r1": [], "r2": []}
    nodes = [_node(n, folder / f"{n}.json5") for n in ("sim", "r1-motion", "r2-motion")]
    try:
        start_router(group, folder, port)
        sim, r1, r2 = (n.open() for n in nodes)
        for robot in received:
            sim.subscribe(
                "cmd/wheels",
                lambda msg, _key, robot=robot: received[robot].append(msg.left),
                robot=robot,
            )
        own = {
            "r1": r1.publisher("cmd/wheels", robot="r1"),
            "r2": r2.publisher("cmd/wheels", robot="r2"),
        }
        deadline = time.monotonic() + 10
        while not all(received.values()) and time.monotonic() < deadline:
            for pub in own.values():
                pub.publish(_wheels(0.1, 0.1), 0)
            sim.poll(0.05)
        assert all(received.values()), received
        r1.publisher("cmd/wheels", robot="r2").publish(_wheels(7.0, 7.0), 0)  # the other robot's
        own["r2"].publish(_wheels(0.2, 0.2), 0)
        deadline = time.monotonic() + 3
        while 0.2 not in received["r2"] and time.monotonic() < deadline:
            sim.poll(0.05)
        assert set(received["r2"]) == {0.1, 0.2}, "r1's motion commanded r2"
    finally:
        for n in nodes:
            n.close()
        group.stop_all()
