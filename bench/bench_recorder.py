"""RecordingWriter sustained write rate for small bus messages, against raw mcap add_message.

Run: python bench/bench_recorder.py [--messages N] [--runs R] [--compression C]
Prints msgs/s, MB/s (payload bytes), bytes on disk per message, the ratio to the 50,000 msg/s
target and the overhead against bare mcap.Writer.add_message on the same payloads (no asserts).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer

import nad.bus_schemas as bus
from nad.services.recorder import RecordingWriter

TARGET_MSGS_PER_S = 50_000.0
ANGLES = [math.radians(a) for a in (90, 45, 10, -10, -45, -90, -180, 180)]


def payloads(n: int) -> list[tuple[str, bytes]]:
    """n small pre-encoded messages over 5 keys, like one control tick after another."""
    out = []
    for i in range(n):
        h = bus.Header(stamp=i * 2_000_000, seq=i // 5, source="sim")
        kind = i % 5
        if kind == 0:
            out.append(("nad/clock", bus.encode(bus.Clock(header=h, tick=i // 5, dt=0.01))))
        elif kind == 1:
            msg = bus.Proximity(header=h, values=[(i + k) % 1024 for k in range(8)], angles=ANGLES)
            out.append(("nad/khepera/sensors/proximity", bus.encode(msg)))
        elif kind == 2:
            msg = bus.Odometry(header=h, left=i * 1e-4, right=i * 1e-4, x=0.5, y=0.5, theta=0.1)
            out.append(("nad/khepera/sensors/odometry", bus.encode(msg)))
        elif kind == 3:
            msg = bus.GripperState(header=h, arm=0.0, opening=1.0, object_present=False)
            out.append(("nad/khepera/sensors/gripper", bus.encode(msg)))
        else:
            out.append(
                (
                    "nad/khepera/cmd/wheels",
                    bus.encode(bus.WheelCommand(header=h, left=0.1, right=0.1)),
                )
            )
    return out


def bench_writer(
    path: Path, messages: list[tuple[str, bytes]], compression: str
) -> tuple[float, int]:
    w = RecordingWriter(
        path, metadata={"bench": "recorder"}, compression=compression, overwrite=True
    )
    start = time.perf_counter()
    for i, (key, payload) in enumerate(messages):
        w.write(key, payload, i)
    w.close()
    return time.perf_counter() - start, path.stat().st_size


def bench_raw(path: Path, messages: list[tuple[str, bytes]], compression: str) -> float:
    kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
    with open(path, "wb") as f:
        start = time.perf_counter()
        w = Writer(f, compression=kinds[compression])
        w.start()
        channels: dict[str, int] = {}
        for i, (key, payload) in enumerate(messages):
            cid = channels.get(key)
            if cid is None:
                cid = channels[key] = w.register_channel(key, "json", 0)
            w.add_message(cid, i, payload, i)
        w.finish()
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"))
    args = parser.parse_args()
    messages = payloads(args.messages)
    payload_bytes = sum(len(p) for _, p in messages)
    print(
        f"{args.messages} messages, mean payload {payload_bytes / args.messages:.0f} B, "
        f"compression {args.compression}, {args.runs} runs"
    )
    with tempfile.TemporaryDirectory() as tmp:
        best = math.inf
        raw_best = math.inf
        for run in range(args.runs):
            seconds, size = bench_writer(Path(tmp) / f"w{run}.mcap", messages, args.compression)
            raw = bench_raw(Path(tmp) / f"raw{run}.mcap", messages, args.compression)
            best, raw_best = min(best, seconds), min(raw_best, raw)
            print(
                f"run {run}: RecordingWriter {args.messages / seconds:,.0f} msg/s "
                f"({payload_bytes / seconds / 1e6:.1f} MB/s, {size / args.messages:.1f} B/msg on disk); "
                f"raw mcap {args.messages / raw:,.0f} msg/s"
            )
        rate = args.messages / best
        print(
            f"best: {rate:,.0f} msg/s, {payload_bytes / best / 1e6:.1f} MB/s; "
            f"target {TARGET_MSGS_PER_S:,.0f} msg/s -> ratio {rate / TARGET_MSGS_PER_S:.2f}; "
            f"raw mcap {args.messages / raw_best:,.0f} msg/s -> recorder overhead "
            f"x{best / raw_best:.2f}"
        )


if __name__ == "__main__":
    main()
