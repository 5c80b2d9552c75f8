"""The recorder's Foxglove channels: bus messages through the Deriver into the recording."""

from __future__ import annotations

import logging

from nad.services.foxglove.arena_layout import ArenaLayout, layout_from_scenario
from nad.services.foxglove.derive import Deriver
from nad.services.recorder.writer import RecordingWriter


class FoxgloveChannels:
    """scenario: the simulated run's scenario (its arena is drawn), or "" for a real robot."""

    def __init__(self, writer: RecordingWriter, scenario: str, offset_ns: int, log: logging.Logger):
        layout: ArenaLayout | None = None
        if scenario:
            try:
                layout = layout_from_scenario(scenario)
            except (ValueError, OSError) as err:
                log.warning(f"no arena in the 3D scene: scenario {scenario!r} unreadable ({err})")
        self.writer, self.log = writer, log
        self.deriver = Deriver(layout, offset_ns)
        self.failures = 0

    def feed(self, key: str, payload: bytes, recv_ns: int) -> None:
        try:
            for d in self.deriver.feed(key, payload):
                s = d.message.get_schema()
                self.writer.write_derived(
                    d.topic, (s.name, s.encoding, s.data), d.message.encode(), d.log_time, recv_ns
                )
        except Exception:  # a conversion bug must not cost the recording
            self.failures += 1
            if self.failures in (1, 10, 100) or self.failures % 1000 == 0:
                self.log.exception(
                    "foxglove channel failed", extra={"fields": {"key": key, "n": self.failures}}
                )
