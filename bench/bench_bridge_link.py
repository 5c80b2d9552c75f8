"""Khepera bridge throughput and latency: sans-IO decoding, emulator, and a real pty round trip.

Run: python bench/bench_bridge_link.py  (prints measured numbers; no pass/fail)
"""

from __future__ import annotations

import time

from nad.services.bridge.emulator.fake_robot import KinematicRobot
from nad.services.bridge.emulator.firmware import FirmwareEmulator
from nad.services.bridge.emulator.pty_port import PtyPort
from nad.services.bridge.protocol import connection as proto
from nad.services.bridge.protocol import requests as cmd
from nad.services.bridge.transport import KheperaLink

CYCLE = [
    cmd.ReadProximity(),
    cmd.ReadEncoders(),
    cmd.ReadArm(),
    cmd.ReadGripper(),
    cmd.ReadObjectSensor(),
]


def per_second(count: int, seconds: float) -> str:
    return f"{count / seconds:,.0f}/s"


def bench_decoder(rounds: int = 4000) -> None:
    emu = FirmwareEmulator(KinematicRobot())
    conn = proto.Connection()
    wire = b"".join(conn.send(r) for r in CYCLE)
    replies = emu.receive(wire)
    conn.reset()
    start = time.perf_counter()
    for _ in range(rounds):
        for r in CYCLE:
            conn.send(r)
        conn.feed(replies)
        while conn.next_event() is not proto.NEED_DATA:
            pass
    elapsed = time.perf_counter() - start
    print(f"decoder: {per_second(rounds * len(CYCLE), elapsed)} replies parsed")
    start = time.perf_counter()
    for _ in range(rounds):
        emu.receive(wire)
    elapsed = time.perf_counter() - start
    print(f"emulator: {per_second(rounds * len(CYCLE), elapsed)} commands answered")


def bench_pty(rounds: int = 300) -> None:
    robot = KinematicRobot()
    with PtyPort(FirmwareEmulator(robot).receive) as port:
        port.start()
        with KheperaLink(port.slave_path, timeout=1.0) as link:
            start = time.perf_counter()
            for _ in range(rounds):
                for r in CYCLE:
                    link.request(r)
            one_by_one = (time.perf_counter() - start) / rounds
            start = time.perf_counter()
            for _ in range(rounds):
                link.pipeline(CYCLE)
            pipelined = (time.perf_counter() - start) / rounds
    print(f"pty sensor cycle ({len(CYCLE)} reads): one by one {one_by_one * 1e3:.2f} ms, ", end="")
    print(f"pipelined {pipelined * 1e3:.2f} ms, ratio {one_by_one / pipelined:.2f}x")
    # at 38400 baud 8N2 (11 bits/byte) the same cycle costs this much wire time on a real robot
    commands = b"".join(r.encode() for r in CYCLE)
    wire_bytes = len(commands) + len(FirmwareEmulator(KinematicRobot()).receive(commands))
    print(f"same cycle on a 38400-baud wire: >= {wire_bytes * 11 / 38400 * 1e3:.1f} ms")


if __name__ == "__main__":
    bench_decoder()
    bench_pty()
