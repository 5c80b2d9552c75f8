from __future__ import annotations

import os

import pytest
from hypothesis import settings

from tests.helpers.procs import ProcessGroup, bus_env, free_port, router_args, wait_listening

# In CI the property tests run the same examples every time (a red build is then reproducible);
# on a developer's machine they explore new ones.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture
def procs(tmp_path):
    group = ProcessGroup(tmp_path)
    try:
        yield group
    finally:
        group.stop_all()


@pytest.fixture
def router(procs):
    """A router of the test's own on a free loopback port; yields the port."""
    port = free_port()
    procs.python("router", *router_args(port))
    wait_listening(port)
    return port


@pytest.fixture
def bus(router, monkeypatch):
    """Point this process's nodes (and children started with procs) at the test router."""
    for k, v in bus_env(router).items():
        monkeypatch.setenv(k, v)
    return router
