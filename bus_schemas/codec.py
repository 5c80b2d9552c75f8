"""Encoding, decoding and JSON Schema of bus messages (JSON on the wire, via msgspec)."""

from __future__ import annotations

import functools
import json
from typing import Any, TypeVar

import msgspec

T = TypeVar("T")

_encoder = msgspec.json.Encoder()


class MalformedMessage(ValueError):
    """A payload that does not decode into its key's type. Names the key and the field."""

    def __init__(self, key: str, type_name: str, detail: str, field: str | None = None):
        self.key = key
        self.type_name = type_name
        self.detail = detail
        self.field = field
        where = f" at field {field!r}" if field else ""
        super().__init__(f"malformed {type_name} on {key!r}{where}: {detail}")


def encode(msg: Any) -> bytes:
    return _encoder.encode(msg)


@functools.cache
def _decoder(ty: type) -> msgspec.json.Decoder:
    return msgspec.json.Decoder(ty)


def _field_of(err: msgspec.ValidationError) -> str | None:
    text = str(err)
    marker = " - at `"
    if marker in text:
        path = text.split(marker, 1)[1].rstrip("`")
        return path.removeprefix("$.").removeprefix("$") or None
    return None


def decode(ty: type[T], payload: bytes | bytearray | memoryview, key: str = "?") -> T:
    """Decode ``payload`` as ``ty``; any failure raises :class:`MalformedMessage`."""
    try:
        return _decoder(ty).decode(payload)
    except msgspec.ValidationError as err:
        detail = str(err).split(" - at `", 1)[0]
        raise MalformedMessage(key, ty.__name__, detail, _field_of(err)) from None
    except msgspec.DecodeError as err:
        raise MalformedMessage(key, ty.__name__, f"not valid JSON ({err})") from None


@functools.cache
def json_schema(ty: type) -> dict:
    """JSON Schema (draft 2020-12) of a message type, self-contained (internal $refs only)."""
    schema = msgspec.json.schema(ty)
    schema.setdefault("$schema", "https://json-schema.org/draft/2020-12/schema")
    if "$ref" in schema and "type" not in schema:
        # Foxglove wants the top level to be an object: inline the referenced definition.
        name = schema["$ref"].rsplit("/", 1)[-1]
        top = dict(schema["$defs"][name])
        top["$defs"] = schema["$defs"]
        top["$schema"] = schema["$schema"]
        schema = top
    return schema


def json_schema_bytes(ty: type) -> bytes:
    return json.dumps(json_schema(ty), sort_keys=True).encode()
