"""The client side of the Foxglove WebSocket protocol, as much as the tests speak of it."""

from __future__ import annotations

import json
import struct


async def subscribe(ws, sub_id: int, channel_id: int) -> None:
    """Subscribe to the channel ``channel_id``; its messages come as subscription ``sub_id``."""
    subscription = {"id": sub_id, "channelId": channel_id}
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [subscription]}))


def message_data(frame: bytes) -> tuple[int, bytes]:
    """(subscription id, payload) of a MESSAGE_DATA frame: op, u32 subscription, u64 log time."""
    sub, _log_time = struct.unpack_from("<IQ", frame, 1)
    return sub, bytes(frame[13:])
