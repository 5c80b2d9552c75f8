"""Read only the header of a bus payload, cheaply (msgspec skips every other field)."""

from __future__ import annotations

import msgspec

from bus_schemas import Header

_U64 = 1 << 64


class _HeaderOnly(msgspec.Struct):
    header: Header


_decoder = msgspec.json.Decoder(_HeaderOnly)


def peek_header(payload: bytes) -> Header | None:
    """The payload's header if it has a valid one (stamp a uint64, seq >= 0), else None."""
    try:
        header = _decoder.decode(payload).header
    except msgspec.MsgspecError:
        return None
    if 0 <= header.stamp < _U64 and header.seq >= 0:
        return header
    return None
