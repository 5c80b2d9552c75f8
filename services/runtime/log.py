"""Structured logging: one line per event, ``time level service: message key=value ...``."""

from __future__ import annotations

import logging
import sys
import threading

from nad.bus_schemas.logs import Level
from nad.bus_schemas.registry import LOG_TEXT_MAX


class _KeyValueFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        base = super().format(record)
        fields = getattr(record, "fields", None)
        if fields:
            base += " " + " ".join(f"{k}={v}" for k, v in fields.items())
        return base


LOG_LEVELS = ("debug", "info", "warning", "error")  # the --log-level choices of every command


def setup_logging(level: str = "info") -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(
        _KeyValueFormatter(
            "%(asctime)s.%(msecs)03d %(levelname)-7s %(name)s: %(message)s", "%H:%M:%S"
        )
    )
    handler.setLevel(level.upper())
    root = logging.getLogger()
    root.handlers[:] = [handler]
    # info and up reach the bus log (BusLogHandler) whatever the terminal shows
    root.setLevel(min(logging.getLevelName(level.upper()), logging.INFO))


def kv(**fields) -> dict:
    """``log.info("dropped", extra=kv(key=k, n=3))`` appends ``key=... n=3`` to the line."""
    return {"fields": fields}


def logged_fields(line: str, message: str) -> dict[str, str] | None:
    """The ``name=value`` fields :func:`kv` appended after ``message`` in a log line; None if the
    line does not hold ``message``."""
    if message not in line:
        return None
    items = (item.partition("=") for item in line.split(message, 1)[1].split())
    return {name: value for name, eq, value in items if eq}


_LEVELS: dict[int, Level] = {
    logging.DEBUG: "debug",
    logging.INFO: "info",
    logging.WARNING: "warning",
    logging.ERROR: "error",
    logging.CRITICAL: "critical",
}


def level_name(levelno: int) -> Level:
    """The LogLine level of a logging level number (between levels: the one below)."""
    return _LEVELS.get(levelno) or next(
        (name for no, name in sorted(_LEVELS.items(), reverse=True) if levelno >= no), "debug"
    )


class BusLogHandler(logging.Handler):
    """Publishes every record that passes the root logger's level as a ``LogLine`` on the bus.

    ``send(level, name, message, file, line)`` does the publishing (it must not block: the
    node gives it a dropping publisher). Records logged while sending, such as the bus
    library's own, are not sent again.
    """

    def __init__(self, send):
        super().__init__()
        self._send = send
        self._busy = threading.local()

    def emit(self, record: logging.LogRecord) -> None:
        if getattr(self._busy, "on", False) or record.name.startswith("zenoh"):
            return
        self._busy.on = True
        try:
            text = record.getMessage()
            fields = getattr(record, "fields", None)
            if fields:
                text += " " + " ".join(f"{k}={v}" for k, v in fields.items())
            if record.exc_info:
                text += "\n" + logging.Formatter().formatException(record.exc_info)
            if len(text) > LOG_TEXT_MAX:  # or every receiver would drop it as oversize
                text = text[: LOG_TEXT_MAX - 40] + f" ... ({len(text)} characters, cut)"
            self._send(
                level_name(record.levelno), record.name, text, record.pathname, record.lineno
            )
        except Exception:  # a log line must never take its service down
            pass
        finally:
            self._busy.on = False
