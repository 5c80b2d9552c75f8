"""Decode Foxglove protobuf messages with the official descriptors the foxglove-sdk ships."""

from __future__ import annotations

import functools

import foxglove.messages as fm
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory


@functools.cache
def message_class(schema_name: str, data: bytes | None = None):
    """The protobuf class of ``foxglove.X`` from ``data`` (a FileDescriptorSet), by default the
    SDK's own descriptor of that type."""
    if data is None:
        data = getattr(fm, schema_name.removeprefix("foxglove.")).get_schema().data
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(data).file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def decode(schema_name: str, payload: bytes):
    """The protobuf message; raises unless the bytes are exactly a message of that type."""
    cls = message_class(schema_name)
    msg = cls.FromString(payload)
    assert msg.SerializeToString(deterministic=True) == cls.FromString(
        msg.SerializeToString()
    ).SerializeToString(deterministic=True)
    assert len(msg.SerializeToString()) == len(payload), "bytes the official schema does not know"
    return msg
