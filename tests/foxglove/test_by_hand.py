"""The README's "by hand" run with a Foxglove client connected from before the first tick.

Router, ``nad foxglove``, a WebSocket client, ``nad record``, ``nad console`` (on the wall clock),
organization, vision and motion with ``--lockstep``, then ``nad-sim --lockstep``: the client
receives every message of every key the recording holds (the first and the last, the goal's
"reached" included), and the recording has one clock and opens without an alert.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from collections import defaultdict

import pytest
import websockets

from nad.bus_schemas import GoalStatus, LogLine, decode, topic_for_key
from nad.bus_schemas.header import peek_header
from nad.services.recorder.clock import WALL_CLOCK_NS
from nad.services.recorder.reader import info, open_recording
from tests.foxglove.test_recording import alerts
from tests.foxglove.ws_client import message_data, subscribe
from tests.helpers.probe import probe
from tests.helpers.procs import bus_env, free_port, wait_listening
from tests.helpers.runs import GOAL_1A
from tests.helpers.waits import wait_until

pytestmark = pytest.mark.timeout(240)
CAMERA = "nad/khepera/camera/image"  # served only as foxglove/camera_image


class Client:
    """A Foxglove WebSocket client in a thread: subscribes to every channel it is told of."""

    def __init__(self, port: int):
        self.port = port
        self.got: dict[str, list[bytes]] = defaultdict(list)
        self.hello = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)

    async def _run(self) -> None:
        async with websockets.connect(
            f"ws://127.0.0.1:{self.port}/",
            subprotocols=["foxglove.websocket.v1"],
            max_size=None,
            open_timeout=10,
        ) as ws:
            topics: dict[int, str] = {}
            while not self._stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    continue
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "serverInfo":
                        self.hello.set()
                    for ch in msg.get("channels", []):
                        topics[ch["id"]] = ch["topic"]
                        await subscribe(ws, ch["id"], ch["id"])
                else:
                    sub, payload = message_data(frame)
                    self.got[topics[sub]].append(payload)


def _streams(payloads) -> set[tuple[str, int]]:
    return {(h.source, h.seq) for h in map(peek_header, payloads) if h is not None}


def _wait_for_every_recorded_message(out, client: Client, procs) -> dict[str, list[bytes]]:
    """The recording's bus messages by key, once the client has every one (but the camera's,
    which it gets as foxglove/camera_image)."""
    recorded: dict[str, list[bytes]] = defaultdict(list)
    for m in open_recording(out):
        if not m.key.startswith("foxglove/"):
            recorded[m.key].append(m.payload)
    wanted = {k: _streams(v) for k, v in recorded.items() if k != CAMERA}

    def seen_all():
        return all(_streams(client.got.get(k, [])) >= s for k, s in wanted.items())

    try:
        wait_until(seen_all, 30, "the client has every recorded message")
    except AssertionError:
        short = {k: len(s - _streams(client.got.get(k, []))) for k, s in wanted.items()}
        pytest.fail(
            f"messages the client missed, per key: { {k: n for k, n in short.items() if n} }\n"
            f"{procs.errors('foxglove')[-2000:]}",
            pytrace=False,
        )
    return recorded


def _stop_console_heard_on_the_bus(console, port: int) -> None:
    """Stop the console; its "stopping" line is on the wall clock, after the last tick, and on
    the bus (so also at the recorder, which takes nothing once stopping) before the recorder
    is stopped."""
    with probe(port) as node:
        said: list[LogLine] = []
        node.subscribe("log", lambda m, _k: said.append(m))
        node.sync()
        console.terminate()

        def stopping() -> bool:
            return any(
                m.header.source == "console" and m.message.startswith("stopping") for m in said
            )

        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not stopping():
            node.poll(0.05)
        assert stopping(), [m.message for m in said]
    console.wait(timeout=20)


def _start_task_1a(procs, env, out):
    """Recorder (into ``out``), console, the lockstep services and the simulator (22 s of task
    1A) by hand, as separate commands; (the console's process, the simulator's)."""
    procs.nad("recorder", "record", "-o", str(out), env=env)
    console = procs.nad("console", "console", "--port", "0", "--scenario", "task1a", env=env)
    procs.service("organization", "--lockstep", *GOAL_1A, env=env)
    procs.service("vision", "--lockstep", env=env)
    procs.service("motion", "--lockstep", env=env)
    sim = procs.service(
        "sim",
        "--scenario",
        "task1a",
        "--lockstep",
        "--duration",
        "22",
        "--wait-for",
        "organization,vision,motion,recorder,foxglove,console",
        env=env,
    )
    return console, sim


def test_a_client_from_before_the_run_sees_everything_and_the_recording_has_one_clock(
    procs, tmp_path
):
    port, fport = free_port(), free_port()
    env = bus_env(port)
    procs.service("router", "--listen", f"tcp/127.0.0.1:{port}")
    wait_listening(port)
    procs.nad(
        "foxglove",
        "foxglove",
        "--port",
        str(fport),
        "--scenario",
        "task1a",
        env=env,
    )
    wait_until(
        lambda: "Foxglove WebSocket on" in procs.output("foxglove"), 30, "nad foxglove ready"
    )
    client = Client(fport)
    try:
        assert client.hello.wait(10)
        out = tmp_path / "by-hand.mcap"
        console, sim = _start_task_1a(procs, env, out)
        assert sim.wait(timeout=180) == 0, procs.errors("sim")[-2000:]
        _stop_console_heard_on_the_bus(console, port)
        recorder = next(p for n, p in procs.procs if n == "recorder")
        recorder.terminate()
        assert recorder.wait(timeout=30) == 0, procs.errors("recorder")[-2000:]

        recorded = _wait_for_every_recorded_message(out, client, procs)
    finally:
        client.stop()

    _check_every_stream_from_its_start(client)
    _check_one_clock(recorded, out)


def _check_every_stream_from_its_start(client) -> None:
    """The client saw the goal reached, every stream from its first message, and Foxglove's own."""
    status = [decode(GoalStatus, p).state for p in client.got["nad/khepera/org/goal/status"]]
    assert status[0] == "active" and "reached" in status, status
    for key, payloads in client.got.items():  # every stream from its first message
        t = topic_for_key(key)
        if t is not None and t.suffix != "log" and payloads:
            assert min(h.seq for h in map(peek_header, payloads)) == 0, key
    assert len(client.got["foxglove/tf"]) > 0 and len(client.got["foxglove/camera_image"]) > 0


def _check_one_clock(recorded, out) -> None:
    # one clock: sim time from 0, the console's wall-clock lines placed on it
    stamps = [peek_header(p).stamp for v in recorded.values() for p in v]
    assert any(s >= WALL_CLOCK_NS for s in stamps) and any(s < WALL_CLOCK_NS for s in stamps)
    summary = info(out)
    assert summary.end_ns < WALL_CLOCK_NS and summary.duration_s < 30, summary.format()
    assert summary.loss.lost == 0
    problems, _ = alerts(out)
    assert problems == []
