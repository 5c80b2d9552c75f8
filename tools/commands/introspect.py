"""ROS-style introspection of a running system: ``nad status | echo | hz | keys``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import deque

import msgspec

from nad.bus_schemas import (
    MSGPACK,
    TOPICS,
    MalformedMessage,
    decode,
    encode_json,
    payload_wire,
    schema_name,
    topic_for_key,
)
from nad.bus_schemas.header import peek_header
from nad.bus_schemas.registry import BY_SUFFIX
from nad.services.dataflow import flow
from nad.services.runtime.config import add_bus_arguments
from nad.services.runtime.liveliness import ALIVE_PREFIX
from nad.services.runtime.node import Node
from nad.tools.commands.cli_node import open_cli_node


def resolve_key(key: str, robot: str) -> str:
    """A registered suffix (``sensors/proximity``) becomes ``nad/<robot>/...``; anything else is used as is."""
    t = BY_SUFFIX.get(key)
    return t.key(robot) if t is not None else key


def unknown_key(key: str) -> str:
    """Why nothing can be expected on ``key`` (a key, not a pattern, outside the registry), or ""."""
    if "*" in key or topic_for_key(key) is not None:
        return ""
    return f"{key} is not a key of the registry (`nad keys` lists them)"


# ---- status --------------------------------------------------------------------------------
def live_services(node: Node, timeout_s: float = 1.0) -> list[tuple[str, str, str]]:
    found = []
    for reply in node.require_session().liveliness().get(f"{ALIVE_PREFIX}/**", timeout=timeout_s):
        if reply.ok is None:
            continue
        parts = str(reply.ok.key_expr).split("/")[2:]
        if len(parts) >= 3:
            found.append((parts[0], parts[1], parts[2]))
    return sorted(set(found))


def cmd_status(args) -> int:
    node = open_cli_node(args)
    if node is None:
        return 3
    try:
        deadline = time.monotonic() + args.wait
        want = set(args.expect.split(",")) if args.expect else set()
        while True:
            services = live_services(node)
            names = {s for _, s, _ in services}
            if not want - names or time.monotonic() >= deadline:
                break
            time.sleep(0.2)
    finally:
        node.close()
    if args.json:
        print(json.dumps([{"robot": r, "service": s, "zid": z} for r, s, z in services]))
    elif not services:
        print("no live services")
    else:
        print(f"{'ROBOT':<12} {'SERVICE':<16} ZID")
        for r, s, z in services:
            print(f"{r:<12} {s:<16} {z}")
    missing = want - {s for _, s, _ in services}
    if missing:
        print(f"missing: {', '.join(sorted(missing))}", file=sys.stderr)
        return 1
    return 0


# ---- echo ------------------------------------------------------------------------------------
def _summarize(value, limit: int):
    """Shorten long arrays and binary fields for a human reader."""
    if isinstance(value, dict):
        return {k: _summarize(v, limit) for k, v in value.items()}
    if isinstance(value, list) and len(value) > limit:
        return [_summarize(v, limit) for v in value[:limit]] + [f"... {len(value) - limit} more"]
    if isinstance(value, list):
        return [_summarize(v, limit) for v in value]
    if isinstance(value, str) and len(value) > 80:
        return value[:40] + f"... ({len(value)} chars)"
    return value


def cmd_echo(args) -> int:
    node = open_cli_node(args)
    if node is None:
        return 3
    key = resolve_key(args.key, args.robot)
    count = 1 if args.once else args.count
    received = 0
    unknown = unknown_key(key)
    if unknown:
        print(f"nad echo: {unknown}; listening anyway", file=sys.stderr, flush=True)

    def on_raw(k: str, payload: bytes, _enc: str) -> None:
        nonlocal received
        print(_echo_text(k, payload, args.json, args.max_items), flush=True)
        received += 1
        if count and received >= count:
            node.stop()

    try:
        node.subscribe_raw(key, on_raw)
        node.run(duration_s=args.timeout)
    finally:
        node.close()
    if received == 0:
        within = f" within {args.timeout} s" if args.timeout is not None else ""
        why = f": {unknown}" if unknown else ""
        print(f"nad echo: nothing arrived on {key}{within}{why}", file=sys.stderr)
        return 1
    if count and received < count:
        print(
            f"nad echo: {received} of {count} messages on {key} within {args.timeout} s",
            file=sys.stderr,
        )
        return 1
    return 0


def _echo_text(k: str, payload: bytes, as_json: bool, max_items: int) -> str:
    """What nad echo prints for one message on key ``k``: its JSON (a MessagePack one decoded),
    or a header line and the message with long parts summarized; a malformed one said so."""
    t = topic_for_key(k)
    if as_json:
        if t is not None and payload_wire(payload) == MSGPACK:  # the camera frame: JSON for people
            try:
                payload = encode_json(decode(t.type, payload, k))
            except MalformedMessage as err:
                payload = f"--- {k} (malformed: {err})".encode()
        return payload.decode("utf-8", "replace")
    if t is not None:
        try:
            body = msgspec.to_builtins(decode(t.type, payload, k))
        except MalformedMessage as err:
            return f"--- {k} (malformed: {err})"
    else:
        try:
            body = json.loads(payload)
        except ValueError:
            body = payload[:200].decode("utf-8", "replace")
    return f"--- {k}\n{json.dumps(_summarize(body, max_items), indent=1)}"


# ---- hz ----------------------------------------------------------------------------------------
class RateMeter:
    """Message rate over a sliding window and sequence gaps per source."""

    def __init__(self, window: int = 100):
        self.times: deque[float] = deque(maxlen=window)
        self.last_seq: dict[str, int] = {}
        self.gaps = 0
        self.count = 0

    def add(self, t: float, source: str | None, seq: int | None) -> None:
        self.times.append(t)
        self.count += 1
        if source is not None and seq is not None:
            prev = self.last_seq.get(source)
            if prev is not None and seq > prev + 1:
                self.gaps += seq - prev - 1
            self.last_seq[source] = seq

    def rate(self) -> float:
        if len(self.times) < 2 or self.times[-1] == self.times[0]:
            return 0.0
        return (len(self.times) - 1) / (self.times[-1] - self.times[0])


def cmd_hz(args) -> int:
    node = open_cli_node(args)
    if node is None:
        return 3
    key = resolve_key(args.key, args.robot)
    meter = RateMeter(args.window)

    def on_raw(_k: str, payload: bytes, _enc: str) -> None:
        header = peek_header(payload)
        if header is None:
            meter.add(time.monotonic(), None, None)
        else:
            meter.add(time.monotonic(), header.source, header.seq)

    def report() -> None:
        print(
            f"{key}: rate {meter.rate():8.2f} Hz  messages {meter.count}  gaps {meter.gaps}",
            flush=True,
        )

    try:
        node.subscribe_raw(key, on_raw)
        node.every(args.interval, report)
        node.run(duration_s=args.duration)
    finally:
        node.close()
    report()
    return 0 if meter.count else 1


# ---- keys -----------------------------------------------------------------------------------------
def cmd_keys(args) -> int:
    rows = [
        (
            t.key(args.robot),
            schema_name(t.type),
            t.delivery + (" query" if t.query else ""),
            flow(t.suffix),
        )
        for t in TOPICS
    ]
    if args.json:
        print(
            json.dumps(
                [dict(zip(("key", "type", "delivery", "flow"), r, strict=True)) for r in rows]
            )
        )
        return 0
    w = max(len(r[0]) for r in rows)
    print(f"{'KEY':<{w}}  {'TYPE':<22} {'DELIVERY':<14} FLOW")
    for r in rows:
        print(f"{r[0]:<{w}}  {r[1]:<22} {r[2]:<14} {r[3]}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("status", help="list live services (from their liveliness tokens)")
    add_bus_arguments(p)
    p.add_argument("--expect", help="comma-separated services that must be live (exit 1 otherwise)")
    p.add_argument(
        "--wait", type=float, default=0.0, metavar="S", help="wait up to S s for --expect"
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_status)

    p = sub.add_parser(
        "echo", help="print decoded messages of a key (suffix like org/behaviors, or a full key)"
    )
    add_bus_arguments(p)
    p.add_argument("key")
    p.add_argument("--once", action="store_true", help="print one message and exit")
    p.add_argument(
        "--count", type=int, default=0, help="exit after N messages (0 = run until interrupted)"
    )
    p.add_argument("--json", action="store_true", help="print the raw JSON payload, one per line")
    p.add_argument("--timeout", type=float, default=None, metavar="S", help="give up after S s")
    p.add_argument(
        "--max-items", type=int, default=12, help="shorten arrays longer than this (default 12)"
    )
    p.set_defaults(func=cmd_echo)

    p = sub.add_parser("hz", help="message rate and sequence gaps of a key")
    add_bus_arguments(p)
    p.add_argument("key")
    p.add_argument(
        "--window", type=int, default=100, help="messages in the rate window (default 100)"
    )
    p.add_argument("--interval", type=float, default=1.0, metavar="S", help="report every S s")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S s")
    p.set_defaults(func=cmd_hz)

    p = sub.add_parser("keys", help="the key registry: every key, its type, delivery and flow")
    p.add_argument("--robot", default="khepera")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_keys)
