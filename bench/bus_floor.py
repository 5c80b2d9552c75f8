"""The bus's own floor: a path of bare Zenoh publishers and subscribers, no nad code.

Used by the benchmarks to print each figure beside what Zenoh alone takes on the same path:
same payload sizes, the same number of processes and hops through one router (client mode; or
peer to peer with the router for discovery, ``--mode peer``), the same rate (only the port
helpers come from nad, for setting up). Also runnable by hand:

    python bench/bus_floor.py --frames 400 --rate 22.2 --sizes 58000,1200,120

Each stage is a separate process: ``router`` (a Zenoh session in router mode) and ``relay``
(subscribe to one key, put a payload of a given size on the next, carrying the first 8 bytes,
the stamp, through). This process puts the first payload and times the last one's arrival.
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import zenoh

from nad.tools.launch.processes import (  # setup only, not on the measured path
    free_port,
    wait_listening,
)

STAMP = struct.Struct("<q")


def _config(mode: str, listen: str | None = None, connect: str | None = None) -> zenoh.Config:
    """Loopback only, explicit endpoints, no multicast scouting (as every nad session); a peer
    listens on an ephemeral loopback port, as nad's peers do, and learns the others by gossip."""
    if mode == "peer" and listen is None:
        listen = "tcp/127.0.0.1:0"
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps([listen] if listen else []))
    c.insert_json5("connect/endpoints", json.dumps([connect] if connect else []))
    return c


def run_router(endpoint: str) -> None:
    with zenoh.open(_config("router", listen=endpoint)):
        threading.Event().wait()


def run_relay(endpoint: str, key_in: str, key_out: str, size: int, mode: str = "client") -> None:
    with zenoh.open(_config(mode, connect=endpoint)) as session:
        pub = session.declare_publisher(key_out)
        pad = bytes(max(0, size - STAMP.size))

        def forward(sample: zenoh.Sample) -> None:
            pub.put(bytes(sample.payload)[: STAMP.size] + pad)

        session.declare_subscriber(key_in, forward)
        token = session.liveliness().declare_token(f"floor/alive/{key_out}")  # noqa: F841 (held)
        threading.Event().wait()


def floor_latency(
    sizes: tuple[int, ...], frames: int, rate_hz: float, mode: str = "client"
) -> np.ndarray:
    """Round-trip times (ms) of ``frames`` stamped payloads through len(sizes) - 1 relays: a
    payload of sizes[0] goes out, each relay answers with the next size, the last comes back.
    mode: ``client`` (every hop through the router) or ``peer`` (the router only for discovery)."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    me = os.path.abspath(__file__)
    keys = [f"floor/k{i}" for i in range(len(sizes))]
    procs = [subprocess.Popen([sys.executable, me, "router", endpoint])]
    try:
        if not wait_listening(port):
            raise SystemExit(f"bare router on port {port} did not start")
        for i in range(1, len(sizes)):
            procs.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        me,
                        "relay",
                        endpoint,
                        keys[i - 1],
                        keys[i],
                        str(sizes[i]),
                        mode,
                    ]
                )
            )
        return _measure(endpoint, keys, sizes[0], frames, rate_hz, len(sizes) - 1, mode)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def _measure(
    endpoint: str, keys: list[str], size: int, frames: int, rate_hz: float, relays: int, mode: str
) -> np.ndarray:
    got: dict[int, float] = {}
    with zenoh.open(_config(mode, connect=endpoint)) as session:
        session.declare_subscriber(
            keys[-1],
            lambda s: got.setdefault(STAMP.unpack_from(bytes(s.payload))[0], time.perf_counter()),
        )
        end = time.monotonic() + 20
        while sum(r.ok is not None for r in session.liveliness().get("floor/alive/**")) < relays:
            if time.monotonic() > end:
                raise SystemExit("the bare relays did not start")
            time.sleep(0.05)
        time.sleep(0.5)
        pub = session.declare_publisher(keys[0])
        pad = bytes(max(0, size - STAMP.size))
        sent: dict[int, float] = {}
        period, next_due = 1.0 / rate_hz, time.perf_counter()
        for i in range(frames + 20):
            next_due += period
            while (wait := next_due - time.perf_counter()) > 0:
                time.sleep(min(wait, 0.005))
            sent[i] = time.perf_counter()
            pub.put(STAMP.pack(i) + pad)
        time.sleep(1.0)
    return np.array([got[i] - t for i, t in sorted(sent.items())[20:] if i in got]) * 1e3


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "router":
        return run_router(sys.argv[2])
    if len(sys.argv) > 1 and sys.argv[1] == "relay":
        return run_relay(sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5]), *sys.argv[6:7])
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument("--rate", type=float, default=22.2)
    parser.add_argument("--sizes", default="58000,1200,120", help="payload bytes per hop")
    parser.add_argument("--mode", choices=("client", "peer"), default="client")
    args = parser.parse_args()
    lat = floor_latency(
        tuple(int(s) for s in args.sizes.split(",")), args.frames, args.rate, args.mode
    )
    print(
        f"bare zenoh, {len(lat)} answered: p50 {np.percentile(lat, 50):.3f} ms, "
        f"p99 {np.percentile(lat, 99):.3f} ms"
    )


if __name__ == "__main__":
    main()
