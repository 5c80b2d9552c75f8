"""``nad status | echo | hz | keys`` against running nodes, as subprocesses."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time

from tests.helpers.procs import REPO

NAD = [sys.executable, "-m", "nad.tools.nad"]


def nad(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run([*NAD, *args], capture_output=True, text=True, timeout=timeout, cwd=REPO)


def test_status_echo_hz_against_a_live_node(bus, procs):
    procs.python("toy", "-m", "tests.helpers.rate_pub", "50")
    r = nad("status", "--expect", "toy", "--wait", "10")
    assert r.returncode == 0, r.stderr
    assert re.search(r"khepera\s+toy\s+\w+", r.stdout)

    r = nad("echo", "sensors/proximity", "--once", "--timeout", "10")
    assert r.returncode == 0, r.stderr
    assert "--- nad/khepera/sensors/proximity" in r.stdout
    body = json.loads(r.stdout.split("\n", 1)[1])
    assert len(body["values"]) == 8 and body["header"]["source"] == "toy"

    r = nad("echo", "sensors/proximity", "--count", "3", "--json", "--timeout", "10")
    lines = [json.loads(x) for x in r.stdout.splitlines()]
    assert len(lines) == 3
    assert [x["header"]["seq"] for x in lines] == list(
        range(lines[0]["header"]["seq"], lines[0]["header"]["seq"] + 3)
    )

    r = nad("hz", "sensors/proximity", "--duration", "2.5", "--interval", "1")
    assert r.returncode == 0, r.stderr
    last = r.stdout.strip().splitlines()[-1]
    rate = float(re.search(r"rate\s+([\d.]+) Hz", last).group(1))
    assert 35 < rate < 65, last
    assert "gaps 0" in last


def test_status_reports_a_missing_service(bus):
    r = nad("status", "--expect", "nosuchservice", "--wait", "0.5")
    assert r.returncode == 1
    assert "missing: nosuchservice" in r.stderr


def test_echo_of_an_unknown_key_says_so_and_fails(bus):
    r = nad("echo", "no/such", "--timeout", "1")
    assert r.returncode == 1
    assert "no/such is not a key of the registry" in r.stderr
    assert "nothing arrived on no/such within 1.0 s" in r.stderr


def test_echo_of_a_silent_registered_key_says_nothing_arrived(bus):
    r = nad("echo", "sensors/proximity", "--timeout", "1")
    assert r.returncode == 1
    assert "nothing arrived on nad/khepera/sensors/proximity within 1.0 s" in r.stderr
    assert "registry" not in r.stderr


def test_keys_lists_the_registry():
    r = nad("keys", "--json")
    rows = json.loads(r.stdout)
    keys = {row["key"]: row["type"] for row in rows}
    assert keys["nad/khepera/sensors/proximity"] == "nad.Proximity.v1"
    assert keys["nad/clock"] == "nad.Clock.v1"
    assert nad("keys", "--robot", "r2").stdout.count("nad/r2/") == len(rows) - 1


def test_unreachable_bus_fails_clearly():
    r = nad("status", "--connect", "tcp/127.0.0.1:1")
    assert r.returncode == 3
    assert "cannot reach the bus" in r.stderr


def test_sigterm_ends_a_node_within_two_seconds(bus, procs):
    p = procs.python("toy", "-m", "tests.helpers.rate_pub", "20")
    assert nad("status", "--expect", "toy", "--wait", "10").returncode == 0
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    rc = p.wait(timeout=5)
    assert time.monotonic() - t0 < 2.0
    assert rc == 0
    assert "stopping signal=SIGTERM" in procs.errors("toy")
    # Its liveliness token is gone, i.e. the session was closed.
    r = nad("status", "--json")
    assert "toy" not in {row["service"] for row in json.loads(r.stdout)}


def test_goal_without_an_organization_says_so(bus):
    r = nad("goal", "deliver", "--object", "green", "--ground", "lightblue", "--timeout", "1")
    assert r.returncode == 1
    assert (
        "no GoalRequest handler answered on nad/khepera/org/goal (is the service running?)"
        in r.stderr
    )
    r = nad("goal", "deliver", "--param", "broken")
    assert r.returncode == 2 and "expected NAME=VALUE" in r.stderr


def test_echo_shows_a_msgpack_camera_frame_as_json(bus):
    import threading

    import numpy as np

    from nad.bus_schemas import CameraModel
    from nad.services.camera.core import camera_image
    from nad.services.runtime import Node

    model = CameraModel.from_fov(4, 3, hfov=1.0, vfov=0.8, cam_height=0.05, tilt=0.3)
    frame = camera_image(np.full((3, 4, 3), 7, np.uint8), 5, model)
    with Node("cam") as node:
        pub = node.publisher("camera/image")
        assert str(pub.encoding).startswith("application/msgpack;nad.CameraImage")
        done = threading.Event()

        def send() -> None:
            while not done.wait(0.05):
                pub.publish(frame)

        threading.Thread(target=send, daemon=True).start()
        try:
            raw = nad("echo", "camera/image", "--once", "--json", "--timeout", "10")
            pretty = nad("echo", "camera/image", "--once", "--timeout", "10")
        finally:
            done.set()
    assert raw.returncode == 0, raw.stderr
    body = json.loads(raw.stdout)
    assert (body["width"], body["height"], body["header"]["source"]) == (4, 3, "cam")
    assert (
        body["data"] == "BwcHBwcHBwcHBwcHBwcHBwcHBwcHBwcHBwcHBwcHBwcHBwcH"
    )  # 36 bytes of 7, base64
    assert pretty.returncode == 0 and "--- nad/khepera/camera/image" in pretty.stdout
