"""Which MCAP schema a bus key gets, and whether the camera schema passes as foxglove.RawImage."""

from __future__ import annotations

import functools
import struct
from dataclasses import dataclass

from nad import bus_schemas
from nad.bus_schemas import CameraImage

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"
# Bus payloads in msgpack (the camera frame). Neither Foxglove nor Lichtblick decodes a channel of
# message encoding "msgpack" (an alert, and the topic is dropped), so such a payload is recorded as
# a ros1 message of one field, ``uint8[] msgpack``: a 4-byte little-endian length, then the bus
# payload byte for byte. Both apps (and any ROS-capable reader) decode that; replay and loss
# accounting take the payload back out unchanged. The channel's metadata ``nad.wire`` says so.
# (Recordings made before hold "msgpack" channels with the payload as it is; they still replay.)
# The apps show the frame itself on foxglove/camera_image (foxglove.RawImage).
MSGPACK_ENCODING = "msgpack"
WRAPPED_ENCODING, WRAPPED_SCHEMA_ENCODING = "ros1", "ros1msg"
WIRE_FIELD = "nad.wire"
BUS_ENCODINGS = frozenset({MESSAGE_ENCODING, MSGPACK_ENCODING})
_LENGTH = struct.Struct("<I")
# Channel metadata field naming the nad type (the schema name may be a Foxglove name instead).
TYPE_FIELD = "nad.type"
# Payloads that are not a valid bus message (no JSON encoding on a registered key, or no valid
# header) go, byte for byte, to the channel ``malformed/<key>``, whose metadata names the key and the
# encoding the sample claimed. They count as malformed in the loss accounting; replay skips them.
MALFORMED_PREFIX = "malformed/"
MALFORMED_FIELD = "nad.malformed.key"
MALFORMED_ENCODING_FIELD = "nad.malformed.encoding"
RAW_ENCODING = "application/octet-stream"

# Encodings Foxglove's image panel understands for foxglove.RawImage (a subset is fine).
FOXGLOVE_IMAGE_ENCODINGS = frozenset(
    {
        "rgb8",
        "rgba8",
        "bgr8",
        "bgra8",
        "mono8",
        "mono16",
        "8UC1",
        "8UC3",
        "16UC1",
        "32FC1",
        "yuv422",
        "uyvy",
        "yuyv",
        "bayer_rggb8",
        "bayer_bggr8",
        "bayer_gbrg8",
        "bayer_grbg8",
    }
)


@dataclass(frozen=True)
class ChannelSpec:
    """Schema of a key's channel. ``schema_name == ""`` means schemaless JSON (schema id 0)."""

    schema_name: str
    schema_data: bytes
    type_name: str


SCHEMALESS = ChannelSpec("", b"", "")


@functools.cache
def spec_for_type(ty: type) -> ChannelSpec:
    data = bus_schemas.json_schema_bytes(ty)
    name = bus_schemas.schema_name(ty)
    foxglove_name = getattr(ty, "FOXGLOVE_SCHEMA", None)
    if foxglove_name == CameraImage.FOXGLOVE_SCHEMA and not raw_image_problems(
        bus_schemas.json_schema(ty)
    ):
        return ChannelSpec(foxglove_name, data, name)
    return ChannelSpec(name, data, name)


def spec_for_key(key: str, message_encoding: str = MESSAGE_ENCODING) -> ChannelSpec:
    """The schema of ``key``'s channel of that message encoding (only JSON may pass as Foxglove's;
    a msgpack one is the ros1 wrapper's, see MSGPACK_ENCODING)."""
    topic = bus_schemas.topic_for_key(key)
    if topic is None:
        return SCHEMALESS
    spec = spec_for_type(topic.type)
    if message_encoding != MESSAGE_ENCODING:
        return wrapped_spec(spec.type_name)
    return spec


@functools.cache
def wrapped_spec(type_name: str) -> ChannelSpec:
    """The ros1 schema of the wrapper around a msgpack payload of the nad type ``type_name``."""
    text = (
        f"# {type_name} as it travels on the bus: one msgpack map, byte for byte\nuint8[] msgpack\n"
    )
    return ChannelSpec(f"nad/{type_name.split('.')[1]}Msgpack", text.encode(), type_name)


def wrap(payload: bytes) -> bytes:
    return _LENGTH.pack(len(payload)) + payload


def unwrap(data: bytes) -> bytes:
    """The payload inside a wrapper (ValueError if ``data`` is not exactly one)."""
    if len(data) < _LENGTH.size or _LENGTH.unpack_from(data)[0] != len(data) - _LENGTH.size:
        raise ValueError(f"not a wrapped payload ({len(data)} bytes)")
    return data[_LENGTH.size :]


def is_bus_channel(channel) -> bool:
    """A channel of bus payloads (JSON, msgpack as it is, or msgpack wrapped)?"""
    return (
        channel.message_encoding in BUS_ENCODINGS
        or channel.metadata.get(WIRE_FIELD) == MSGPACK_ENCODING
    )


def bus_payload(channel, data: bytes) -> bytes:
    """The bus payload a recorded message of a bus channel holds (unwrapped if it was wrapped)."""
    return unwrap(data) if channel.metadata.get(WIRE_FIELD) == MSGPACK_ENCODING else data


def account(tracker, channel, data: bytes) -> None:
    """Loss accounting of one recorded message rebuilt from its channel (a LossTracker)."""
    if is_bus_channel(channel):
        try:
            payload = bus_payload(channel, data)
        except ValueError:
            tracker.count_malformed(channel.topic)
            return
        tracker.observe_payload(channel.topic, payload)
    elif MALFORMED_FIELD in channel.metadata:
        tracker.count_malformed(channel.metadata[MALFORMED_FIELD])


def raw_image_problems(schema: dict) -> list[str]:
    """Why a JSON Schema would not display as foxglove.RawImage (empty list: it would).

    RawImage needs timestamp {sec, nsec}, frame_id, width, height, encoding, step (integers and
    strings as named) and data as a base64 string; extra fields are ignored by Foxglove.
    """
    defs = schema.get("$defs", {})

    def resolve(node: dict) -> dict:
        ref = node.get("$ref", "")
        return defs.get(ref.rsplit("/", 1)[-1], {}) if ref.startswith("#/$defs/") else node

    props = schema.get("properties", {})
    problems = []
    wanted = {"frame_id": "string", "width": "integer", "height": "integer", "step": "integer"}
    for name, kind in wanted.items():
        if resolve(props.get(name, {})).get("type") != kind:
            problems.append(f"{name} must be a JSON {kind}")
    stamp = resolve(props.get("timestamp", {}))
    for part in ("sec", "nsec"):
        if stamp.get("properties", {}).get(part, {}).get("type") != "integer":
            problems.append(f"timestamp.{part} must be an integer")
    encoding = resolve(props.get("encoding", {}))
    values = encoding.get("enum")
    if values is not None:
        unknown = [v for v in values if v not in FOXGLOVE_IMAGE_ENCODINGS]
        if unknown:
            problems.append(f"encoding values {unknown} are not Foxglove image encodings")
    elif encoding.get("type") != "string":
        problems.append("encoding must be a string")
    data = resolve(props.get("data", {}))
    if data.get("type") != "string" or data.get("contentEncoding") != "base64":
        problems.append("data must be a base64 string")
    missing = [
        n
        for n in ("timestamp", "frame_id", "width", "height", "encoding", "step", "data")
        if n not in schema.get("required", [])
    ]
    if missing:
        problems.append(f"fields {missing} must be required")
    return problems
