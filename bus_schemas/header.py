"""The header every bus message starts with."""

from __future__ import annotations

import msgspec


class Header(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Who sent a message, when, and its place in the sender's stream.

    stamp:  nanoseconds; simulation time while a sim clock runs, else wall time (Unix epoch).
    seq:    per-publisher counter starting at 0, so a receiver can count lost messages.
    source: publisher id, ``<service>`` or ``<service>/<instance>``.
    """

    stamp: int
    seq: int
    source: str


class Message(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """Base of every bus message type. ``SCHEMA`` names the type and ``VERSION`` its revision."""

    header: Header

    SCHEMA = "nad.Message"
    VERSION = 1
