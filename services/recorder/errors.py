"""Errors of the recorder package; each message names the file it is about."""


class RecordingError(Exception):
    """A recording that cannot be read or written as asked."""


class NotMcap(RecordingError):
    """The file is not MCAP at all (wrong magic bytes)."""
