"""The recorder node: every message under ``nad/**`` into MCAP, with loss accounting.

Zenoh callbacks only put the sample into a bounded queue (never blocking the bus); a writer
thread drains it into the file. The queue is bounded in messages and in payload bytes; a full
queue is counted per key as loss and reported, never silent. A payload over its key's max bytes
(oversize) and a malformed one are written unparsed while the evidence budget lasts, then
counted as skipped (see budget). On SIGINT/SIGTERM the queue is drained and the file finished.
Once subscribed, it asks the publishers of kept topics (the registry's ``history``: a goal's
status) for what they sent before it was up, and writes that first.
"""

from __future__ import annotations

import argparse
import collections
import sys
import threading
import time

import zenoh

from nad.bus_schemas.registry import late_joiner_keys
from nad.services.recorder.budget import EvidenceBudget, max_bytes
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
LATE_JOIN_TIMEOUT_S = 2.0  # the longest a start-up waits for the kept topics' histories


class Recorder:
    """The recorder service: Zenoh samples of the selected keys go through a bounded queue
    (drops counted per key) to a drain thread that writes them with :class:`RecordingWriter`."""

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
            out,
            metadata=run_metadata(
                scenario=scenario, goal=meta.pop("goal", ""), network_file=network, **meta
            ),
            flush_interval_s=s.flush_interval,
            split_size=s.split_size,
            split_duration=s.split_duration,
            overwrite=s.overwrite,
            time_offset_ns=offset,
            evidence=EvidenceBudget(s.evidence_bytes),
        )
        self.foxglove = (
            FoxgloveChannels(self.writer, scenario, offset, node.log) if s.foxglove else None
        )
        # Filled by Zenoh's threads without waking the writer, which takes what came every
        # DRAIN_PERIOD_S: one wake-up per batch instead of one per message (a recording needs
        # no low latency, and every wake-up costs CPU the services share).
        self.queue: collections.deque = collections.deque()
        self.queued_bytes = self.peak_bytes = 0
        self._lock = threading.Lock()  # queued_bytes and the counters, from Zenoh's threads
        self._wake = threading.Event()
        self.dropped: collections.Counter[str] = collections.Counter()
        self.skipped: collections.Counter[str] = collections.Counter()  # oversize, no budget left
        self._told_spent = False
        self.malformed: collections.Counter[str] = collections.Counter()
        self.accept = KeyFilter(s.include, s.exclude)
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._drain, name="recorder-writer", daemon=True)
        # key -> payloads fetched from its publisher's history: written once, not twice
        self._missed: dict[str, set[bytes]] = {}
        for pattern in s.include:
            node.subscribe_callback(pattern, self._on_sample)
        self._take_missed(node)
        self._thread.start()

    def _take_missed(self, node: Node) -> None:
        """The kept topics' histories (what their publishers sent before this recorder
        subscribed) queued ahead of what arrived live meanwhile; a message that came both ways
        is written once."""
        missed = []
        for key_expr in late_joiner_keys():
            replies = node.require_session().get(
                key_expr,
                target=zenoh.QueryTarget.ALL,  # every publisher's history, each reply of each
                consolidation=zenoh.ConsolidationMode.NONE,
                timeout=LATE_JOIN_TIMEOUT_S,
            )
            for reply in replies:
                sample = reply.ok
                key = "" if sample is None else str(sample.key_expr)
                if sample is None or not self.accept(key) or len(sample.payload) > max_bytes(key):
                    continue
                enc = str(sample.encoding) if sample.encoding is not None else None
                missed.append((key, sample.payload.to_bytes(), time.time_ns(), enc, False))
        with self._lock:
            for key, payload, *_ in missed:
                self._missed.setdefault(key, set()).add(payload)
            live = [item for item in self.queue if item[1] not in self._missed.get(item[0], ())]
            self.queue.clear()
            self.queue.extend([*missed, *live])
            self.queued_bytes = sum(len(item[1]) for item in self.queue)
        if missed:
            node.log.info(
                "fetched what kept topics sent before the recorder was up",
                extra={"fields": {"n": len(missed)}},
            )

    def _on_sample(self, sample) -> None:
        key = str(sample.key_expr)
        # stopping: take nothing new, or a system still publishing would keep the drain busy
        if self._done.is_set() or not self.accept(key):
            return
        size = len(sample.payload)
        oversize = size > max_bytes(key)
        evidence = self.writer.evidence
        with self._lock:
            if oversize and not evidence.take(size):  # not even copied out of Zenoh's buffer
                self.skipped[key] += 1
                return
            full = (
                len(self.queue) >= self.settings.queue_size
                or self.queued_bytes + size > self.settings.queue_bytes
            )
            if full:
                self.dropped[key] += 1
                if oversize:
                    evidence.give_back(size)
                return
            self.queued_bytes += size
            self.peak_bytes = max(self.peak_bytes, self.queued_bytes)
        enc = str(sample.encoding) if sample.encoding is not None else None
        payload = sample.payload.to_bytes()
        with self._lock:  # after _take_missed's swap of the queue, never lost in it
            # written from its publisher's history already (only a kept key's payload is hashed)
            if payload in self._missed.get(key, ()):
                self.queued_bytes -= size
                return
            self.queue.append((key, payload, time.time_ns(), enc, oversize))

    def _drain(self) -> None:
        last_progress = time.monotonic()
        while True:
            done = self._done.is_set()  # read first: what was queued before it is all taken below
            while self.queue:
                key, payload, recv_ns, enc, oversize = self.queue.popleft()
                with self._lock:
                    self.queued_bytes -= len(payload)
                if not self.writer.write(key, payload, recv_ns, enc, oversize=oversize):
                    self._note_malformed(key, enc)
                if self.foxglove is not None and not oversize:  # an oversize one is no bus message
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
        if (
            n in (1, 10, 100) or n % 1000 == 0
        ):  # one line, then rarer: a flood must not flood the log
            self.node.log.warning(
                "malformed payload recorded unparsed on its own channel "
                "(while the evidence budget lasts)",
                extra={
                    "fields": {
                        "key": key,
                        "channel": MALFORMED_PREFIX + key,
                        "encoding": encoding,
                        "n": n,
                    }
                },
            )

    def _report_drops(self) -> None:
        if not (self.dropped or self.skipped or self.writer.evidence.exhausted):
            return
        with self._lock:
            dropped, self.dropped = self.dropped, collections.Counter()
            skipped, self.skipped = self.skipped, collections.Counter()
        for key, n in dropped.items():
            self.writer.count_dropped(key, n)
            self.node.log.warning(
                "recorder queue full: messages lost", extra={"fields": {"key": key, "n": n}}
            )
        for key, n in skipped.items():
            self.writer.count_skipped(key, n)
        if self.writer.evidence.exhausted and not self._told_spent:
            self._told_spent = True  # once: the loss summary has the counts per key
            self.node.log.warning(
                "evidence budget spent: malformed and oversize payloads are skipped "
                "from now on, counted",
                extra={
                    "fields": {
                        "bytes": self.writer.evidence.used,
                        "budget": self.writer.evidence.limit,
                    }
                },
            )

    def close(self) -> None:
        self._done.set()
        self._wake.set()  # the drain takes the rest now, not at its next period
        self._thread.join(timeout=30)
        self._report_drops()
        summary = self.writer.close()
        self.node.log.info(
            "queue peak",
            extra={"fields": {"bytes": self.peak_bytes, "budget_bytes": self.settings.queue_bytes}},
        )
        if self.settings.progress:
            print(file=sys.stderr)
        print(f"recorded {self.writer.stats().line()}", file=sys.stderr)
        print(summary.table() if hasattr(summary, "table") else summary, file=sys.stderr)


def checked(args: argparse.Namespace) -> RecorderSettings:
    return RecorderSettings.from_args(args)


def build(node: Node, settings: RecorderSettings):
    return Recorder(node, settings).close
