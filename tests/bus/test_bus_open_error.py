"""A bus that cannot be opened is explained without the bus library's source locations."""

from __future__ import annotations

from nad.services.runtime.config import BusSettings, bus_open_error


def test_an_unreachable_router_is_named_without_rust_paths():
    err = RuntimeError(
        "Unable to connect to any of [Single(tcp/127.0.0.1:1)]. Timeout! at "
        "/root/.cargo/git/checkouts/zenoh-9c599d5ef3e0480e/cc83980/zenoh/src/net/runtime/orchestrator.rs:388."
    )
    text = bus_open_error(err, BusSettings(connect=("tcp/127.0.0.1:1",)))
    assert text.startswith("cannot reach the bus: no router answers at tcp/127.0.0.1:1")
    assert ".rs" not in text and "cargo" not in text


def test_another_failure_keeps_its_message_but_not_the_location():
    text = bus_open_error(RuntimeError("Address in use at /x/y/z.rs:12."), BusSettings())
    assert text == "cannot open the bus: Address in use"
