"""DNS rebinding and cross-site pages in a real browser (Debian's chromium through Playwright).

chromium resolves ``evil.example`` to 127.0.0.1 (``--host-resolver-rules``), as a rebound name
would; the attacker's page at ``http://evil.example:PORT/`` (handed to the browser by Playwright,
as the attacker's server would) opens WebSockets to the console and to ``nad foxglove`` on the
same port. Both servers must refuse them, while their own pages (and a desktop app's file://
page, for nad foxglove) connect.
"""

from __future__ import annotations

import contextlib
import http.server
import threading

import pytest

from nad.services.console.core import ConsoleCore
from nad.services.console.network_view import load_description
from nad.services.console.server import ConsoleServer, bind
from nad.services.foxglove.live import DEFAULT_ORIGINS
from nad.services.foxglove.ws_server import FoxgloveWsServer
from nad.services.organization.node import DEFAULT_NETWORK
from nad.services.runtime.web_access import WebAccess
from tests.console.live import CHROMIUM, needs_chromium
from tests.helpers.procs import free_port

pytestmark = [needs_chromium, pytest.mark.timeout(120), pytest.mark.usefixtures("nothing_beside")]

# Opens a WebSocket and says what came of it: "open" (with the first message) or "refused".
TRY_JS = """async ([url, protocols]) => await new Promise((done) => {
  const ws = protocols ? new WebSocket(url, protocols) : new WebSocket(url);
  const timer = setTimeout(() => done("timeout"), 5000);
  ws.onmessage = (ev) => { clearTimeout(timer); ws.close(); done("open " + String(ev.data).slice(0, 40)); };
  ws.onerror = () => { clearTimeout(timer); done("refused"); };
})"""


@contextlib.contextmanager
def chromium_mapping_evil_to_loopback():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=str(CHROMIUM),
            args=[
                "--no-sandbox",
                "--disable-gpu",
                "--disable-dev-shm-usage",
                "--host-resolver-rules=MAP evil.example 127.0.0.1",
            ],
        )
        try:
            yield b
        finally:
            b.close()


@contextlib.contextmanager
def attacker_server(port: int):
    """A web server on ``port`` (loopback, where chromium maps evil.example), serving one page."""

    class Page(http.server.BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 (the library's name)
            body = b"<html><body>cats</body></html>"
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Connection", "close")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", port), Page)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


def rebound_page(browser, port: int):
    """DNS rebinding: the page of http://evil.example:PORT/ comes from the attacker's server;
    then the name points at this machine, where our server now listens on that port."""
    page = browser.new_page()
    with attacker_server(port):
        page.goto(f"http://evil.example:{port}/")
    return page


def console_on(port: int) -> ConsoleServer:
    _, d = load_description(DEFAULT_NETWORK)
    console = ConsoleServer(ConsoleCore(d), {"network": d}, lambda req: {"accepted": True})
    console.start(bind("127.0.0.1", port))
    return console


def foxglove_on(port: int, app_origin: str) -> FoxgloveWsServer:
    fox = FoxgloveWsServer(
        "test",
        "127.0.0.1",
        port,
        WebAccess.for_server("127.0.0.1", allow_origins=[*DEFAULT_ORIGINS, app_origin]),
    )
    fox.start()
    return fox


def test_a_rebound_page_reaches_neither_server_and_their_own_pages_do(tmp_path):
    cport, fport, aport = free_port(), free_port(), free_port()
    app_origin = f"http://localhost:{aport}"  # a web app given with --allow-origin
    with chromium_mapping_evil_to_loopback() as b:
        evil = rebound_page(b, cport)
        evil_fox = rebound_page(b, fport)
        console, fox = console_on(cport), foxglove_on(fport, app_origin)
        try:
            # the rebound page's own origin (Host and Origin both evil.example:PORT), and loopback
            assert evil.evaluate(TRY_JS, [f"ws://evil.example:{cport}/ws", None]) == "refused"
            assert evil.evaluate(TRY_JS, [f"ws://127.0.0.1:{cport}/ws", None]) == "refused"
            for url in (
                f"ws://evil.example:{fport}/",
                f"ws://127.0.0.1:{fport}/",
                f"ws://localhost:{fport}/",
            ):
                assert evil_fox.evaluate(TRY_JS, [url, ["foxglove.sdk.v1"]]) == "refused", url
            assert (console.refused, fox.refused) == (
                2,
                3,
            )  # refused by the servers, not the browser
            # the page itself, reloaded from the console under the attacker's name: refused
            response = b.new_page().goto(f"http://evil.example:{cport}/")
            assert response.status == 403 and "Host" in response.text()

            own = b.new_page()  # the console's own page: its WebSocket opens and says hello
            own.goto(f"http://127.0.0.1:{cport}/")
            got = own.evaluate(TRY_JS, [f"ws://127.0.0.1:{cport}/ws", None])
            assert got.startswith('open {"type":"hello"'), got
            # an allowed web app's page reaches nad foxglove, with either subprotocol
            app = b.new_page()
            with attacker_server(aport):
                app.goto(app_origin + "/")
            for protocol in ("foxglove.sdk.v1", "foxglove.websocket.v1"):
                got = app.evaluate(TRY_JS, [f"ws://127.0.0.1:{fport}/", [protocol]])
                assert got.startswith('open {"op":"serverInfo"'), (protocol, got)
            # a browser's file:// page sends Origin "null", as any site's sandboxed frame does:
            # refused (the desktop apps send no Origin, and are served)
            html = tmp_path / "page.html"
            html.write_text("<html><body>local</body></html>")
            local = b.new_page()
            local.goto(html.as_uri())
            assert (
                local.evaluate(TRY_JS, [f"ws://127.0.0.1:{fport}/", ["foxglove.sdk.v1"]])
                == "refused"
            )
            assert fox.refused == 4
        finally:
            console.stop()
            fox.stop()
