"""The recorder node: every message under ``nad/**`` into MCAP, with loss accounting.

Zenoh callbacks only put the sample into a bounded queue (never blocking the bus); a writer
thread drains it into the file. A full queue is counted per key as loss and reported, never
silent. On SIGINT/SIGTERM the queue is drained and the file finished.
"""

from __future__ import annotations

import argparse
import collections
import sys
import threading
import time

from nad.services.recorder.channels import MALFORMED_PREFIX
from nad.services.recorder.foxglove_channels import FoxgloveChannels
from nad.services.recorder.keyexpr import KeyFilter
from nad.services.recorder.run_metadata import run_metadata
from nad.services.recorder.settings import RecorderSettings, add_arguments
from nad.services.recorder.writer import RecordingWriter, next_free_name
from nad.services.runtime import Node

__all__ = ["Recorder", "add_arguments", "build", "checked"]
# Not its own lines onto the bus: stamped on the wall clock, they would sit far outside a
# sim-time recording's timeline (they stay in its log file).
BUS_LOG = False
DRAIN_PERIOD_S = 0.02


class Recorder:
    def __init__(self, node: Node, settings: RecorderSettings):
        self.node, self.settings = node, settings
        s = settings
        meta = dict(s.meta)
        network = meta.pop("network_file", None)
        scenario = meta.pop("scenario", "")
        offset = time.time_ns() if s.epoch_time else 0
        if offset:
            meta["time_offset_ns"] = str(offset)  # log time = header.stamp + this
        out = next_free_name(s.out) if s.next_free else s.out
        if out != s.out:
            node.log.warning(f"{s.out} exists; recording to {out}")
        self.writer = RecordingWriter(
            out, metadata=run_metadata(scenario=scenario, goal=meta.pop("goal", ""),
                                            network_file=network, **meta),
            flush_interval_s=s.flush_interval, split_size=s.split_size,
            split_duration=s.split_duration, overwrite=s.overwrite, time_offset_ns=offset)
        self.foxglove = FoxgloveChannels(self.writer, scenario, offset, node.log) if s.foxglove else None
        # Filled by Zenoh's threads without waking the writer, which takes what came every
        # DRAIN_PERIOD_S: one wake-up per batch instead of one per message (a recording needs
        # no low latency, and every wake-up costs CPU the services share).
        self.queue: collections.deque = collections.deque()
        self._wake = threading.Event()
        self.dropped: collections.Counter[str] = collections.Counter()
        self.malformed: collections.Counter[str] = collections.Counter()
        self.accept = KeyFilter(s.include, s.exclude)
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._drain, name="recorder-writer", daemon=True)
        for pattern in s.include:
            node.subscribe_callback(pattern, self._on_sample)
        self._thread.start()

    def _on_sample(self, sample) -> None:
        key = str(sample.key_expr)
        # stopping: take nothing new, or a system still publishing would keep the drain busy
        if self._done.is_set() or not self.accept(key):
            return
        if len(self.queue) >= self.settings.queue_size:
            self.dropped[key] += 1
            return
        enc = str(sample.encoding) if sample.encoding is not None else None
        self.queue.append((key, sample.payload.to_bytes(), time.time_ns(), enc))

    def _drain(self) -> None:
        last_progress = time.monotonic()
        while True:
            done = self._done.is_set()  # read first: what was queued before it is all taken below
            while self.queue:
                key, payload, recv_ns, enc = self.queue.popleft()
                if not self.writer.write(key, payload, recv_ns, enc):
                    self._note_malformed(key, enc)
                if self.foxglove is not None:
                    self.foxglove.feed(key, payload, recv_ns)
            if done:
                break
            self.writer.tick()
            self._report_drops()
            if self.settings.progress and time.monotonic() - last_progress >= 1.0:
                last_progress = time.monotonic()
                print(f"\r{self.writer.stats().line()}   ", end="", file=sys.stderr, flush=True)
            self._wake.wait(DRAIN_PERIOD_S)

    def _note_malformed(self, key: str, encoding: str | None) -> None:
        self.malformed[key] += 1
        n = self.malformed[key]
        if n in (1, 10, 100) or n % 1000 == 0:  # one line, then rarer: a flood must not flood the log
            self.node.log.warning("malformed payload recorded unparsed on its own channel",
                                  extra={"fields": {"key": key, "channel": MALFORMED_PREFIX + key,
                                                    "encoding": encoding, "n": n}})

    def _report_drops(self) -> None:
        if self.dropped:
            for key in list(self.dropped):
                n = self.dropped.pop(key, 0)
                if n:
                    self.writer.count_dropped(key, n)
                    self.node.log.warning("recorder queue full: messages lost", extra={"fields": {"key": key, "n": n}})

    def close(self) -> None:
        self._done.set()
        self._wake.set()  # the drain takes the rest now, not at its next period
        self._thread.join(timeout=30)
        self._report_drops()
        summary = self.writer.close()
        if self.settings.progress:
            print(file=sys.stderr)
        print(f"recorded {self.writer.stats().line()}", file=sys.stderr)
        print(summary.table() if hasattr(summary, "table") else summary, file=sys.stderr)


def checked(args: argparse.Namespace) -> RecorderSettings:
    return RecorderSettings.from_args(args)


def build(node: Node, settings: RecorderSettings):
    return Recorder(node, settings).close
