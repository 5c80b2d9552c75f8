"""Recorder: bus messages into MCAP files (writer), reading/info/recover, and the replay core.

The node binds these pure cores to the bus.
"""

from services.recorder.errors import NotMcap, RecordingError
from services.recorder.keyexpr import KeyFilter, KeyPattern
from services.recorder.loss import LossSummary, StreamLoss
from services.recorder.reader import Info, RecordedMessage, info, open_recording, recording_files
from services.recorder.recover import RecoverReport, recover
from services.recorder.replay import (
    ReplayOptions,
    ScheduledMessage,
    parse_remap,
    run_schedule,
    schedule,
)
from services.recorder.run_metadata import run_metadata
from services.recorder.writer import RecorderStats, RecordingWriter, segment_path

__all__ = [
    "Info", "KeyFilter", "KeyPattern", "LossSummary", "NotMcap", "RecordedMessage",
    "RecorderStats", "RecordingError", "RecordingWriter", "RecoverReport", "ReplayOptions",
    "ScheduledMessage", "StreamLoss", "info", "open_recording", "parse_remap", "recording_files",
    "recover", "run_metadata", "run_schedule", "schedule", "segment_path",
]
