"""Bad console arguments are clear errors that name the argument, never a traceback."""

from __future__ import annotations

import os
import socket
import subprocess
import sys

from tests.helpers.procs import REPO


def console(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "nad.tools.nad", "console", *args],
        cwd=REPO,
        timeout=60,
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
    )


def test_bad_port_is_a_usage_error():
    for bad in ("abc", "70000"):
        r = console("--port", bad)
        assert r.returncode == 2 and "--port" in r.stderr and bad in r.stderr, r.stderr


def test_bad_network_scenario_and_busy_port_name_the_argument(bus):
    r = console("--network", "/nonexistent/net.toml", "--port", "0")
    assert r.returncode == 2 and "/nonexistent/net.toml" in r.stderr and "Traceback" not in r.stderr
    r = console("--scenario", "no-such-scenario", "--port", "0")
    assert r.returncode == 2 and "no-such-scenario" in r.stderr and "Traceback" not in r.stderr
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        r = console("--port", str(port))
    assert r.returncode == 2 and f"--port {port}: cannot listen on 127.0.0.1:{port}" in r.stderr, (
        r.stderr
    )
