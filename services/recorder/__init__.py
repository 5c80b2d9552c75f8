"""Recorder: bus messages into MCAP files (writer), reading/info/recover, and the replay core.

The node binds these pure cores to the bus.
"""

from nad.services.recorder.errors import NotMcap, RecordingError
from nad.services.recorder.keyexpr import KeyFilter, KeyPattern
from nad.services.recorder.loss import LossSummary, StreamLoss
from nad.services.recorder.reader import (
    Info,
    RecordedMessage,
    info,
    open_recording,
    recording_files,
)
from nad.services.recorder.recover import RecoverReport, recover
from nad.services.recorder.replay import (
    ReplayOptions,
    ScheduledMessage,
    parse_remap,
    run_schedule,
    schedule,
)
from nad.services.recorder.run_metadata import run_metadata
from nad.services.recorder.writer import RecorderStats, RecordingWriter, segment_path

__all__ = [
    "Info",
    "KeyFilter",
    "KeyPattern",
    "LossSummary",
    "NotMcap",
    "RecordedMessage",
    "RecorderStats",
    "RecordingError",
    "RecordingWriter",
    "RecoverReport",
    "ReplayOptions",
    "ScheduledMessage",
    "StreamLoss",
    "info",
    "open_recording",
    "parse_remap",
    "recording_files",
    "recover",
    "run_metadata",
    "run_schedule",
    "schedule",
    "segment_path",
]
