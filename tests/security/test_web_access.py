"""The console and nad foxglove refuse other hosts (DNS rebinding), other sites' pages and, beyond
loopback, requests without the token; raw WebSocket clients against the servers in process."""

from __future__ import annotations

import asyncio
import json
import urllib.error
import urllib.request

import pytest
import websockets
from websockets.exceptions import InvalidStatus

from nad.services.console.core import ConsoleCore
from nad.services.console.network_view import load_description
from nad.services.console.server import ConsoleServer, bind
from nad.services.foxglove.ws_server import FoxgloveWsServer, advert
from nad.services.organization.node import DEFAULT_NETWORK
from nad.services.runtime.web_access import WebAccess, WebAccessError, host_name
from tests.foxglove.ws_client import message_data, subscribe
from tests.helpers.procs import free_port

TOKEN = "t0ken-of-twenty-chars"
EVIL = "evil.example"


def test_host_names_and_the_rules():
    assert [
        host_name(h) for h in ("127.0.0.1:80", "[::1]:8080", "LocalHost.", "evil.example:1")
    ] == ["127.0.0.1", "::1", "localhost", "evil.example"]
    a = WebAccess.for_server("127.0.0.1")
    ok = {"host": "localhost:9"}
    assert a.refusal(ok) is None and a.refusal({"host": "[::1]:9"}) is None
    assert a.refusal({"host": "evil.example:9"})[0] == 403
    assert a.refusal({})[0] == 400
    assert a.refusal({**ok, "origin": "http://localhost:9"}) is None  # the server's own page
    for origin in ("http://evil.example:9", "http://localhost:10", "null", "https://localhost:9x"):
        assert a.refusal({**ok, "origin": origin})[0] == 403, origin
    b = WebAccess.for_server("0.0.0.0", ["robot.lan"], ["https://app.foxglove.dev"], TOKEN)
    assert b.refusal({"host": "robot.lan:9"})[0] == 401  # no token
    assert b.refusal({"host": "robot.lan:9"}, "token=" + TOKEN) is None
    assert b.refusal({"host": "robot.lan", "authorization": "Bearer " + TOKEN}) is None
    assert b.refusal({"host": "robot.lan"}, "token=" + TOKEN[:-1] + "x") == (401, "wrong token")
    assert (
        b.refusal({"host": "robot.lan", "origin": "https://app.foxglove.dev"}, "token=" + TOKEN)
        is None
    )
    assert b.refusal({"host": "evil.example"}, "token=" + TOKEN)[0] == 403
    with pytest.raises(WebAccessError, match="needs a token"):
        WebAccess.for_server("0.0.0.0")
    with pytest.raises(WebAccessError, match="16 characters"):
        WebAccess.for_server("127.0.0.1", token="short")
    with pytest.raises(WebAccessError, match="--allow-origin"):
        WebAccess.for_server("127.0.0.1", allow_origins=["app.foxglove.dev"])


# ---- nad foxglove's server ----------------------------------------------------------------------


@pytest.fixture
def foxglove_server():
    servers = []

    def start(access: WebAccess | None = None):
        access = access or WebAccess.for_server(
            "127.0.0.1", allow_origins=["https://app.foxglove.dev"]
        )
        s = FoxgloveWsServer("test", "127.0.0.1", 0, access)
        s.start()
        servers.append(s)
        return s

    yield start
    for s in servers:
        s.stop()


def _via_loopback(url: str) -> dict:
    """Connect to 127.0.0.1 whatever name the URL has (as a rebound DNS name resolves)."""
    port = int(url.split(":")[2].split("/")[0])
    return {"host": "127.0.0.1", "port": port}


async def _hello(url: str, subprotocols, headers=None, origin=None) -> tuple[str, dict]:
    async with websockets.connect(
        url,
        subprotocols=subprotocols,
        additional_headers=headers,
        origin=origin,
        open_timeout=5,
        **_via_loopback(url),
    ) as ws:
        return ws.subprotocol, json.loads(await asyncio.wait_for(ws.recv(), 5))


def _status(coro) -> int:
    with pytest.raises(InvalidStatus) as err:
        asyncio.run(coro)
    return err.value.response.status_code


def test_foxglove_takes_both_subprotocols_and_refuses_a_rebound_host(foxglove_server):
    s = foxglove_server()
    url = f"ws://127.0.0.1:{s.port}/"
    for offered in (
        ["foxglove.websocket.v1"],
        ["foxglove.sdk.v1"],
        ["foxglove.sdk.v1", "foxglove.websocket.v1"],
    ):
        chosen, hello = asyncio.run(_hello(url, offered))
        assert chosen in offered and hello["op"] == "serverInfo"
    assert _status(_hello(url, ["chat"])) == 400
    rebound = f"{EVIL}:{s.port}"  # DNS rebinding: the page's name, with the server's address
    assert (
        _status(_hello(f"ws://{rebound}/", ["foxglove.sdk.v1"], origin=f"http://{rebound}")) == 403
    )
    assert _status(_hello(f"ws://{rebound}/", ["foxglove.sdk.v1"])) == 403
    assert _status(_hello(url, ["foxglove.sdk.v1"], origin="http://evil.example")) == 403
    assert _status(_hello(url, ["foxglove.sdk.v1"], origin="null")) == 403
    assert (
        asyncio.run(_hello(url, ["foxglove.sdk.v1"], origin="https://app.foxglove.dev"))[1]["op"]
        == "serverInfo"
    )
    assert s.refused == 4  # ("chat" fails the subprotocol negotiation, not the access check)


def test_foxglove_beyond_loopback_wants_the_token(foxglove_server):
    s = foxglove_server(WebAccess.for_server("0.0.0.0", ["robot.lan"], token=TOKEN))
    url = f"ws://127.0.0.1:{s.port}/"
    assert _status(_hello(url, ["foxglove.sdk.v1"])) == 401
    assert _status(_hello(url + "?token=nope-nope-nope-nope", ["foxglove.sdk.v1"])) == 401
    assert asyncio.run(_hello(f"ws://robot.lan:{s.port}/?token={TOKEN}", ["foxglove.sdk.v1"]))[1]
    assert asyncio.run(_hello(url, ["foxglove.sdk.v1"], {"Authorization": "Bearer " + TOKEN}))[1]


def test_a_subscriber_gets_every_message_from_the_channels_first(foxglove_server):
    """Messages published before and while the client subscribes all arrive, in order; a late
    client gets the newest (the last 100 log lines) at once."""
    s = foxglove_server()
    spec = advert("json", "", "", b"")

    async def session(n_before: int, publish_while: int) -> dict[str, list[bytes]]:
        async with websockets.connect(
            f"ws://127.0.0.1:{s.port}/", subprotocols=["foxglove.sdk.v1"]
        ) as ws:
            got: dict[str, list[bytes]] = {}
            by_sub: dict[int, str] = {}
            for i in range(publish_while):
                s.publish("nad/khepera/sensors/proximity", spec, b"%d" % i, i)
            while sum(map(len, got.values())) < n_before + publish_while:
                frame = await asyncio.wait_for(ws.recv(), 5)
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    for ch in msg.get("channels", []):
                        by_sub[ch["id"]] = ch["topic"]
                        got.setdefault(ch["topic"], [])
                        await subscribe(ws, ch["id"], ch["id"])
                else:
                    sub, payload = message_data(frame)
                    got[by_sub[sub]].append(payload)
            return got

    got = asyncio.run(session(0, 50))
    assert got["nad/khepera/sensors/proximity"] == [b"%d" % i for i in range(50)]
    for i in range(150):
        s.publish("nad/khepera/log", spec, b"line %d" % i, i)
    late = asyncio.run(session(101, 0))
    assert late["nad/khepera/log"] == [b"line %d" % i for i in range(50, 150)]
    assert late["nad/khepera/sensors/proximity"] == [b"49"]


# ---- the console ---------------------------------------------------------------------------------


@pytest.fixture
def console():
    servers = []

    def start(access: WebAccess | None = None) -> int:
        _, d = load_description(DEFAULT_NETWORK)
        server = ConsoleServer(
            ConsoleCore(d), {"network": d}, lambda req: {"accepted": True}, access or WebAccess()
        )
        port = free_port()
        server.start(bind("127.0.0.1", port))
        servers.append(server)
        return port

    yield start
    for s in servers:
        s.stop()


def _http(url: str, headers: dict | None = None) -> int:
    try:
        with urllib.request.urlopen(
            urllib.request.Request(url, headers=headers or {}), timeout=5
        ) as r:
            return r.status
    except urllib.error.HTTPError as err:
        return err.code


async def _console_hello(url: str, headers=None, origin=None) -> dict:
    async with websockets.connect(
        url, additional_headers=headers, origin=origin, open_timeout=5, **_via_loopback(url)
    ) as ws:
        return json.loads(await asyncio.wait_for(ws.recv(), 5))


def test_the_console_refuses_a_rebound_host_and_other_origins(console):
    port = console()
    url = f"ws://127.0.0.1:{port}/ws"
    assert asyncio.run(_console_hello(url))["type"] == "hello"
    assert asyncio.run(_console_hello(url, origin=f"http://127.0.0.1:{port}"))["type"] == "hello"
    rebound = f"{EVIL}:{port}"
    assert _status(_console_hello(f"ws://{rebound}/ws", origin=f"http://{rebound}")) == 403
    assert _status(_console_hello(url, origin="http://evil.example")) == 403
    assert _http(f"http://127.0.0.1:{port}/") == 200
    assert _http(f"http://127.0.0.1:{port}/", {"Host": rebound}) == 403
    assert _http(f"http://127.0.0.1:{port}/network.json", {"Host": rebound}) == 403


def test_the_console_beyond_loopback_wants_the_token(console):
    port = console(WebAccess.for_server("0.0.0.0", ["robot.lan"], token=TOKEN))
    base = f"127.0.0.1:{port}"
    assert _http(f"http://{base}/") == 401
    assert _http(f"http://{base}/?token={TOKEN}") == 200
    assert _http(f"http://{base}/static/console.js") == 200  # the package's own files
    assert _http(f"http://{base}/static/console.js", {"Host": f"{EVIL}:{port}"}) == 403
    assert _status(_console_hello(f"ws://{base}/ws")) == 403  # closed before accepting
    hello = asyncio.run(
        _console_hello(f"ws://robot.lan:{port}/ws?token={TOKEN}", origin=f"http://robot.lan:{port}")
    )
    assert hello["type"] == "hello"


def test_a_client_that_stops_reading_is_bounded_in_bytes(foxglove_server):
    """200 x 1 MB to a subscriber that reads nothing: its queue stays within CLIENT_BYTES, the rest
    is dropped and counted (the bus side never waits)."""
    from nad.services.foxglove.ws_server import CLIENT_BYTES

    s = foxglove_server()
    spec = advert("json", "", "", b"")
    s.publish("nad/khepera/camera/image", spec, b"x", 0)

    async def stalled() -> tuple[int, int]:
        async with websockets.connect(
            f"ws://127.0.0.1:{s.port}/", subprotocols=["foxglove.sdk.v1"], max_size=None
        ) as ws:
            while True:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 5))
                if msg["op"] == "advertise":
                    break
            await subscribe(ws, 1, 1)
            await asyncio.sleep(0.2)
            # from here on nothing is read: the library holds 16 frames, then TCP pushes back
            for i in range(200):
                s.publish("nad/khepera/camera/image", spec, bytes(1 << 20), i)
            for _ in range(100):  # until the server took every publish
                await asyncio.sleep(0.05)
                (client,) = s.clients
                if client.dropped + client.out.qsize() >= 150:
                    break
            return client.queued_bytes, client.dropped

    queued, dropped = asyncio.run(stalled())
    assert queued <= CLIENT_BYTES and dropped >= 100, (queued, dropped)
