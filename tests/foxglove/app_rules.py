"""What Foxglove and Lichtblick do with an MCAP file's channels, as rules in Python.

Both apps open a file by parsing every channel (their ``parseChannel``): a channel it throws on
raises an error alert ("Error in topic ...") and the topic is dropped; attachments are ignored.
The rules, from the apps' mcap-support package:

- message encoding ``json``: no schema, or schema encoding ``jsonschema`` whose JSON Schema
  converts (``parseJsonSchema``): every object ``"type": "object"``; each property a boolean,
  string (``contentEncoding`` absent or ``base64``), number, integer, object (recursively), an
  array of one of those (strings without contentEncoding), or ``oneOf`` of number consts; no
  ``$ref`` is resolved, so a property without one of these types fails.
- ``protobuf``: schema encoding ``protobuf``, a FileDescriptorSet holding the schema's name.
- ``flatbuffer``: schema encoding ``flatbuffer``.
- ``ros1``: schema encoding ``ros1msg`` (``cdr``: ``ros2msg``, ``ros2idl`` or ``omgidl``), not
  empty (except std_msgs/Empty).
- anything else (``msgpack``, ``cbor``, ``application/octet-stream``, ...): "Unsupported encoding".
- a channel naming a schema id the file does not hold: "Missing schema info".

Then each message is deserialized when a panel shows it; ``deserialize`` here does what the
apps do (JSON.parse plus base64 fields, protobuf decode, the ros1 reader) and raises where
they would.
"""

from __future__ import annotations

import base64
import json
import re
import struct
from collections.abc import Callable

from tests.foxglove.proto import message_class

_ROS1_PRIMITIVES = {
    "bool",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "float32",
    "float64",
    "string",
    "time",
    "duration",
    "byte",
    "char",
}
_FIXED = {
    "bool": 1,
    "int8": 1,
    "uint8": 1,
    "byte": 1,
    "char": 1,
    "int16": 2,
    "uint16": 2,
    "int32": 4,
    "uint32": 4,
    "float32": 4,
    "int64": 8,
    "uint64": 8,
    "float64": 8,
    "time": 8,
    "duration": 8,
}
Deserializer = Callable[[bytes], object]


class ChannelError(Exception):
    """The alert an app raises for a channel."""


def parse_channel(message_encoding: str, schema) -> Deserializer:
    """The deserializer the apps build for a channel, or ChannelError with their message.
    schema: an mcap Schema record or None (schema id 0)."""
    if (
        schema is not None
        and schema.encoding in ("ros1msg", "ros2msg", "ros2idl")
        and not schema.data
        and schema.name not in ("std_msgs/Empty", "std_msgs/msg/Empty")
    ):
        raise ChannelError(f"Schema for {schema.name} is empty")
    if message_encoding == "json":
        if schema is not None and schema.encoding != "jsonschema":
            raise ChannelError(f"json with schema encoding {schema.encoding!r} is not supported")
        post: Callable[[dict], object] = lambda v: v  # noqa: E731
        if schema is not None and schema.data:
            root = json.loads(schema.data)
            if not isinstance(root, dict):
                raise ChannelError(
                    f"Invalid schema, expected JSON object, got {type(root).__name__}"
                )
            post = _json_fields(root, [])
        return lambda data: post(json.loads(data))
    if message_encoding in ("protobuf", "flatbuffer"):
        if schema is None or schema.encoding != message_encoding:
            raise ChannelError(f"{message_encoding} needs a {message_encoding} schema")
        if message_encoding == "flatbuffer":
            return lambda data: data
        try:
            cls = message_class(schema.name, schema.data)
        except KeyError as err:
            raise ChannelError(f"{schema.name} not in its descriptor set ({err})") from None
        return lambda data: cls.FromString(data)
    if message_encoding == "ros1":
        if schema is None or schema.encoding != "ros1msg":
            raise ChannelError("ros1 needs a ros1msg schema")
        return _ros1_reader(schema.data.decode())
    if message_encoding == "cdr":
        if schema is None or schema.encoding not in ("ros2msg", "ros2idl", "omgidl"):
            raise ChannelError("cdr needs a ros2msg, ros2idl or omgidl schema")
        return lambda data: data
    raise ChannelError(f"Unsupported encoding {message_encoding}")


def _json_fields(schema: dict, path: list[str]) -> Callable[[dict], object]:
    """parseJsonSchema's conversion of one object schema; returns the value post-processing."""
    where = ".".join(path) or "<root>"
    if schema.get("type") != "object":
        raise ChannelError(f'Expected "type": "object" for {where}, got {schema.get("type")!r}')
    steps: list[Callable[[dict], None]] = []
    for name, field in (schema.get("properties") or {}).items():
        at = ".".join([*path, name])
        if isinstance(field.get("oneOf"), list):
            if not all(isinstance(alt.get("const"), int | float) for alt in field["oneOf"]):
                raise ChannelError(
                    f"Unsupported type for {at}: oneOf alternatives must have number values"
                )
            continue
        kind = field.get("type")
        if kind in ("boolean", "number", "integer"):
            continue
        if kind == "string":
            encoding = field.get("contentEncoding")
            if encoding == "base64":
                steps.append(_base64_step(name, at))
            elif encoding is not None:
                raise ChannelError(f"Unsupported contentEncoding {encoding!r} in {at}")
        elif kind == "object":
            steps.append(_nested_step(name, _json_fields(field, [*path, name])))
        elif kind == "array":
            items = field.get("items") or {}
            item_kind = items.get("type")
            if item_kind == "string" and items.get("contentEncoding") is not None:
                raise ChannelError(f"Unsupported contentEncoding for array item {at}")
            if item_kind == "object":
                steps.append(_array_step(name, _json_fields(items, [*path, name])))
            elif item_kind not in ("boolean", "string", "number", "integer"):
                raise ChannelError(f"Unsupported type {item_kind!r} for array item {at}")
        else:
            raise ChannelError(f"Unsupported type {kind!r} for {at}")

    def post(value: dict) -> dict:
        for step in steps:
            step(value)
        return value

    return post


def _base64_step(name: str, at: str) -> Callable[[dict], None]:
    def step(value: dict) -> None:
        if isinstance(value.get(name), str):
            try:
                value[name] = base64.b64decode(value[name], validate=True)
            except ValueError:
                raise ValueError(f"Failed to decode base64 data for {at}") from None

    return step


def _nested_step(name: str, post) -> Callable[[dict], None]:
    def step(value: dict) -> None:
        if isinstance(value.get(name), dict):
            value[name] = post(value[name])

    return step


def _array_step(name: str, post) -> Callable[[dict], None]:
    def step(value: dict) -> None:
        if isinstance(value.get(name), list):
            value[name] = [post(v) for v in value[name]]

    return step


def _ros1_reader(text: str) -> Deserializer:
    """A ros1 reader for flat definitions of primitive fields and arrays (what nad writes)."""
    fields = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line:  # a comment, or a constant
            continue
        m = re.fullmatch(r"([a-z0-9_]+)(\[(\d*)\])?\s+([A-Za-z_][A-Za-z0-9_]*)", line)
        if m is None or m.group(1) not in _ROS1_PRIMITIVES:
            raise ChannelError(f"ros1 definition not understood: {line!r}")
        fields.append((m.group(1), m.group(2) is not None, m.group(3), m.group(4)))
    if not fields:
        raise ChannelError("ros1 definition without fields")

    def read(data: bytes) -> dict:
        out, at = {}, 0
        for kind, is_array, fixed, name in fields:
            count = 1
            if is_array:
                if fixed:
                    count = int(fixed)
                else:
                    (count,), at = struct.unpack_from("<I", data, at), at + 4
            if kind == "string":
                raise ValueError("strings are not read here")
            size = _FIXED[kind] * count
            if at + size > len(data):
                raise ValueError(f"{name}: {size} bytes past the end of a {len(data)}-byte message")
            out[name] = data[at : at + size]
            at += size
        if at != len(data):
            raise ValueError(f"{len(data) - at} bytes after the message")
        return out

    return read
