"""The calibration tests' console: a core and its web server without a bus, under starlette's
TestClient, calibrating into the test's folder; yields (core, server, client, announced)."""

from __future__ import annotations

import pytest
from starlette.testclient import TestClient

from tests.console.calibration_scene import URL, console_server


@pytest.fixture
def console(tmp_path):
    announced: list[str] = []
    core, server = console_server(tmp_path / "calibration", announced)
    with TestClient(server.asgi, base_url=URL) as client:
        yield core, server, client, announced
