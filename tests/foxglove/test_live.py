"""``nad foxglove`` during a run: a Foxglove WebSocket client sees the channels and decodes them."""

from __future__ import annotations

import asyncio
import base64
import json
import time

import jsonschema
import pytest
import websockets

from tests.foxglove.proto import message_class
from tests.foxglove.ws_client import message_data, subscribe
from tests.helpers.procs import free_port, wait_listening
from tests.helpers.runs import GOAL_1A, SIM_1A_REAL_TIME

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
WANTED = ("nad/khepera/org/state", "foxglove/camera_image", "foxglove/tf")
MESSAGE_DATA = 0x01


async def _session(port: int, timeout_s: float) -> tuple[str, dict, dict]:
    """Connect, wait for the wanted channels, subscribe, collect a few messages of each."""
    deadline = time.monotonic() + timeout_s
    async with websockets.connect(
        f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, max_size=None, open_timeout=10
    ) as ws:
        channels: dict[str, dict] = {}
        got: dict[str, list[bytes]] = {t: [] for t in WANTED}
        by_sub: dict[int, str] = {}
        while time.monotonic() < deadline and any(len(v) < 3 for v in got.values()):
            try:
                frame = await asyncio.wait_for(
                    ws.recv(), timeout=max(0.1, deadline - time.monotonic())
                )
            except TimeoutError:
                break
            if isinstance(frame, str):
                op = json.loads(frame)
                if op.get("op") == "advertise":
                    for ch in op["channels"]:
                        channels[ch["topic"]] = ch
                        if ch["topic"] in WANTED and ch["topic"] not in by_sub.values():
                            sub = len(by_sub) + 1
                            by_sub[sub] = ch["topic"]
                            await subscribe(ws, sub, ch["id"])
            elif frame[0] == MESSAGE_DATA:
                sub, payload = message_data(frame)
                got[by_sub[sub]].append(payload)
        return ws.subprotocol, channels, got


@pytest.mark.timeout(90)
def test_a_foxglove_client_sees_and_decodes_the_live_bus(router, procs):
    port = free_port()
    env = {"NAD_CONNECT": f"tcp/127.0.0.1:{router}", "NAD_MODE": "client"}
    procs.nad(
        "foxglove",
        "foxglove",
        "--port",
        str(port),
        "--scenario",
        "task1a",
        env=env,
    )
    procs.service("organization", *GOAL_1A, env=env)
    procs.service("sim", *SIM_1A_REAL_TIME, "--duration", "60", env=env)
    wait_listening(port, timeout_s=20)
    subprotocol, channels, got = asyncio.run(_session(port, timeout_s=40))
    logs = "\n".join(
        f"--- {n}\n{procs.errors(n)[-1500:]}" for n in ("foxglove", "organization", "sim")
    )

    assert subprotocol in SUBPROTOCOLS
    assert {"nad/khepera/sim/truth", "foxglove/scene", *WANTED} <= set(channels), (
        sorted(channels),
        logs,
    )
    # the frame travels as msgpack, which Foxglove cannot read: it comes only as foxglove.RawImage
    assert "nad/khepera/camera/image" not in channels
    for topic in WANTED:
        if len(got[topic]) < 3:  # pytest.fail: the whole of the logs, not an assertion's cut repr
            pytest.fail(
                f"{topic}: {len(got[topic])} messages; per channel "
                f"{ {t: len(v) for t, v in got.items()} }\n{logs}",
                pytrace=False,
            )
    _check_decodes(channels, got)


def test_the_live_view_drops_oversize_payloads_and_bounds_its_queue_in_bytes():
    from types import SimpleNamespace

    import zenoh

    from nad.services.foxglove.live import LiveView

    view = LiveView(server=None, layout=None, offset_ns=0)
    view.max_queued_bytes = 10_000

    def sample(key: str, n: int):
        return SimpleNamespace(key_expr=key, payload=zenoh.ZBytes(b"x" * n))

    view.on_sample(
        sample("nad/khepera/sensors/proximity", 1_000_000)
    )  # a proximity message is ~260 B
    assert view.oversize["nad/khepera/sensors/proximity"] == 1 and view.queue.empty()
    for _ in range(5):
        view.on_sample(sample("nad/khepera/log", 3_000))
    assert (
        view.queue.qsize() == 3
        and view.dropped["nad/khepera/log"] == 2
        and view.queued_bytes == 9_000
    )


def _check_decodes(channels: dict, got: dict) -> None:
    """The network's state by its JSON schema, the camera frame and the transforms by their
    protobuf descriptors, as a Foxglove client decodes them."""
    ch = channels["nad/khepera/org/state"]
    assert ch["encoding"] == "json" and ch["schemaEncoding"] == "jsonschema"
    schema = json.loads(ch["schema"])
    for payload in got["nad/khepera/org/state"]:
        jsonschema.validate(json.loads(payload), schema)
    image = channels["foxglove/camera_image"]
    assert image["encoding"] == "protobuf" and image["schemaName"] == "foxglove.RawImage"
    raw = message_class(image["schemaName"], base64.b64decode(image["schema"]))
    for payload in got["foxglove/camera_image"]:
        frame = raw.FromString(payload)
        assert frame.encoding == "bgr8" and len(frame.data) == frame.step * frame.height > 0
    state = json.loads(got["nad/khepera/org/state"][-1])
    assert len(state["u"]) == len(state["m"]) > 100
    tf = channels["foxglove/tf"]
    assert tf["encoding"] == "protobuf"
    cls = message_class(tf["schemaName"], base64.b64decode(tf["schema"]))
    frames = {cls.FromString(p).child_frame_id for p in got["foxglove/tf"]}
    assert "robot" in frames
