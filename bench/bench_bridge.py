"""Bridge serial loop against the emulated Khepera on a pty (no bus): poll rate reached, time of
one pipelined poll, and the latency from a wheel command to the robot executing it.

    python bench/bench_bridge.py [--seconds 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from nad.bus_schemas import Message
from nad.services.bridge.emulator.emulation import EmulatedKhepera
from nad.services.bridge.loop import LoopSettings, SerialLoop
from nad.services.bridge.readings import POLL_REQUESTS
from nad.services.bridge.transport import KheperaLink


class CountingSink:
    """The bridge loop's sink: counts the proximity polls it publishes."""

    def __init__(self) -> None:
        self.polls = 0

    def publish(self, suffix: str, stamp: int, msg: Message) -> None:
        if suffix == "sensors/proximity":
            self.polls += 1


def poll_rate(emu: EmulatedKhepera, rate: float, seconds: float) -> float:
    sink = CountingSink()
    loop = SerialLoop(KheperaLink(emu.path), sink, LoopSettings(rate_hz=rate))
    loop.start()
    time.sleep(0.3)
    start, polls = time.monotonic(), sink.polls
    time.sleep(seconds)
    achieved = (sink.polls - polls) / (time.monotonic() - start)
    loop.stop()
    return achieved


def exchange_times(emu: EmulatedKhepera, count: int) -> list[float]:
    times = []
    with KheperaLink(emu.path) as link:
        for _ in range(count):
            t0 = time.perf_counter()
            link.pipeline(list(POLL_REQUESTS))
            times.append(time.perf_counter() - t0)
    return times


def command_latency(emu: EmulatedKhepera, count: int) -> list[float]:
    loop = SerialLoop(KheperaLink(emu.path), CountingSink(), LoopSettings(deadman_s=10.0))
    loop.start()
    time.sleep(0.3)
    latencies = []
    for i in range(count):
        speed = 0.008 * (1 + i % 50)
        seen = len(emu.commands("wheels"))
        t0 = time.monotonic()
        loop.on_wheels(speed, speed)
        while len(emu.commands("wheels")) == seen:
            time.sleep(0.0005)
        latencies.append(emu.commands("wheels")[-1][0] - t0)
        time.sleep(0.02)
    loop.stop()
    return latencies


def ms(values: list[float]) -> str:
    ordered = sorted(values)
    p95 = ordered[int(0.95 * (len(ordered) - 1))]
    return f"median {statistics.median(values) * 1e3:.2f} ms  p95 {p95 * 1e3:.2f} ms  max {max(values) * 1e3:.2f} ms"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    with (
        tempfile.TemporaryDirectory() as tmp,
        EmulatedKhepera(link_path=str(Path(tmp) / "k")) as emu,
    ):
        for rate in (20.0, 50.0, 1000.0):
            achieved = poll_rate(emu, rate, args.seconds)
            print(
                f"poll rate asked {rate:7.1f} Hz  achieved {achieved:7.1f} Hz  ratio {achieved / rate:.3f}"
            )
        print(
            f"one pipelined poll ({len(POLL_REQUESTS)} requests) on the pty: {ms(exchange_times(emu, 200))}"
        )
        print(f"wheel command -> robot executes it:       {ms(command_latency(emu, 100))}")


if __name__ == "__main__":
    main()
