"""Log lines become LogLine fields; a failing or re-entrant send never reaches the caller."""

from __future__ import annotations

import logging

from nad.services.runtime.log import BusLogHandler, kv, level_name


def test_records_become_log_lines_with_their_fields():
    sent = []
    log = logging.getLogger("test.buslog")
    handler = BusLogHandler(lambda *a: sent.append(a))
    log.addHandler(handler)
    try:
        log.warning("queue full", extra=kv(key="nad/x", n=3))
        log.error("boom")
    finally:
        log.removeHandler(handler)
    assert [(s[0], s[1], s[2]) for s in sent] == [
        ("warning", "test.buslog", "queue full key=nad/x n=3"),
        ("error", "test.buslog", "boom"),
    ]
    assert sent[0][3].endswith("test_bus_log.py") and sent[0][4] > 0
    assert level_name(25) == "info" and level_name(logging.CRITICAL) == "critical"


def test_a_failing_or_logging_send_is_contained():
    log = logging.getLogger("test.buslog2")
    calls = []

    def send(*a):
        calls.append(a)
        log.warning("logged while sending")  # would recurse
        raise RuntimeError("bus gone")

    handler = BusLogHandler(send)
    log.addHandler(handler)
    try:
        log.warning("hello")
    finally:
        log.removeHandler(handler)
    assert len(calls) == 1


def test_nodes_sharing_a_process_send_each_line_once(bus):
    from nad.services.runtime import Node

    with Node("first") as a, Node("second") as b:
        handlers = [h for h in logging.getLogger().handlers if isinstance(h, BusLogHandler)]
        assert len(handlers) == 1 and a._log_handler is handlers[0] and b._log_handler is None
    assert not [h for h in logging.getLogger().handlers if isinstance(h, BusLogHandler)]
