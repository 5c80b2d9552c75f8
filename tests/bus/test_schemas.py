"""Every registered type: encodes to JSON that its generated JSON Schema and the flattened one written
into recordings accept, and decodes back equal."""

from __future__ import annotations

import json

import jsonschema
import pytest
from hypothesis import given, settings

from nad.bus_schemas import (
    TOPICS,
    CameraImage,
    MalformedMessage,
    Proximity,
    decode,
    encode,
    encode_json,
    json_schema,
    json_schema_bytes,
    message_types,
    topic_for_key,
)
from tests.helpers.examples import example_of

TYPES = message_types()


def _has_null(value) -> bool:
    if isinstance(value, dict):
        return any(_has_null(v) for v in value.values())
    if isinstance(value, list):
        return any(_has_null(v) for v in value)
    return value is None


@pytest.mark.parametrize("ty", TYPES, ids=lambda t: t.__name__)
def test_roundtrip_and_schema(ty):
    """Each drawn message satisfies both the generated schema and the flattened one written into
    recordings (tests/bus/test_flat_schema.py checks that one against Foxglove's rules): one draw
    of examples for both, as drawing them is most of the cost."""
    validator = jsonschema.Draft202012Validator(json_schema(ty))
    written = jsonschema.Draft202012Validator(json.loads(json_schema_bytes(ty)))

    @settings(max_examples=40, deadline=None)
    @given(example_of(ty))
    def check(msg):
        payload = encode_json(msg)  # the JSON form (recordings, nad echo)
        body = json.loads(payload)
        validator.validate(body)
        assert not _has_null(body)  # no null is ever sent (the written schema has none)
        written.validate(body)
        assert decode(ty, payload) == msg
        assert decode(ty, encode(msg)) == msg  # the wire form (msgpack for the camera frame)

    check()


def test_every_topic_has_a_documented_key():
    readme = (
        __import__("pathlib").Path(__file__).parents[2] / "bus_schemas" / "README.md"
    ).read_text()
    for t in TOPICS:
        assert t.key("<robot>") in readme or t.key() in readme, t.suffix
        assert t.type.__name__ in readme


def test_image_data_is_base64_in_the_schema():
    data = json_schema(CameraImage)["properties"]["data"]
    assert data == {"type": "string", "contentEncoding": "base64"}
    for field in ("timestamp", "frame_id", "width", "height", "encoding", "step", "data"):
        assert field in json_schema(CameraImage)["properties"]


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (b'{"header":{"stamp":1,"seq":"x","source":"s"},"values":[],"angles":[]}', "header.seq"),
        (b'{"header":{"stamp":1,"seq":0,"source":"s"},"values":[1.5],"angles":[]}', "values[0]"),
        (b'{"header":{"stamp":1,"seq":0,"source":"s"},"values":[]}', None),
        (b'{"header":{"stamp":1,"seq":0,"source":"s"},"values":[],"angles":[],"extra":1}', None),
        (b"not json", None),
        (b"", None),
    ],
)
def test_malformed_payload_names_key_and_field(payload, field):
    key = "nad/khepera/sensors/proximity"
    with pytest.raises(MalformedMessage) as info:
        decode(Proximity, payload, key)
    err = info.value
    assert err.key == key and key in str(err)
    assert err.type_name == "Proximity"
    if field is not None:
        assert err.field == field and field in str(err)


def test_keys_resolve_to_their_topics():
    for t in TOPICS:
        assert topic_for_key(t.key("r2")) is t
    assert topic_for_key("nad/khepera/unknown") is None
    assert topic_for_key("other/khepera/cmd/wheels") is None


def test_the_camera_frame_is_msgpack_and_its_old_json_form_still_decodes():
    import msgspec

    from nad.bus_schemas import (
        MSGPACK,
        CameraModel,
        Header,
        Time,
        payload_wire,
        wire,
        wire_encoding,
    )

    frame = CameraImage(
        header=Header(stamp=5, seq=1, source="sim"),
        timestamp=Time(0, 5),
        frame_id="camera",
        width=2,
        height=1,
        encoding="bgr8",
        step=6,
        data=bytes(range(6)),
        camera=CameraModel(
            height=0.05, tilt=0.3, hfov=1.0, vfov=0.8, fx=1.0, fy=1.0, cx=0.5, cy=0.0
        ),
    )
    binary, text = encode(frame), encode_json(frame)
    assert (
        wire(CameraImage) == MSGPACK
        and payload_wire(binary) == MSGPACK
        and payload_wire(text) == "json"
    )
    assert binary == msgspec.msgpack.encode(frame) and bytes(range(6)) in binary  # the pixels raw
    assert decode(CameraImage, binary) == decode(CameraImage, text) == frame
    assert wire_encoding(CameraImage) == "application/msgpack;nad.CameraImage.v1"
    assert wire_encoding(CameraImage, text) == "application/json;nad.CameraImage.v1"
    with pytest.raises(MalformedMessage, match="not valid msgpack"):
        decode(CameraImage, binary[:-3], "nad/khepera/camera/image")
    with pytest.raises(
        MalformedMessage, match="not valid JSON"
    ):  # only the camera frame is msgpack
        decode(Proximity, msgspec.msgpack.encode({"values": [1], "angles": [0.0]}))
