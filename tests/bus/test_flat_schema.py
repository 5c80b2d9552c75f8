"""The schema written for every registered type is one Foxglove's JSON-Schema reader accepts."""

from __future__ import annotations

import json

import jsonschema
import pytest

from nad.bus_schemas import (
    json_schema,
    json_schema_bytes,
    message_types,
)
from nad.bus_schemas.flat_schema import flatten, problems

TYPES = message_types()


@pytest.mark.parametrize("ty", TYPES, ids=lambda t: t.__name__)
def test_written_schema_follows_foxglove_rules(ty):
    """The schema written for ``ty``; that every message of the type satisfies it is checked on
    tests/bus/test_schemas.py's drawn examples (one draw for both schemas)."""
    written = json.loads(json_schema_bytes(ty))
    assert problems(written) == []
    assert "$ref" not in json.dumps(written) and "$defs" not in written
    jsonschema.Draft202012Validator.check_schema(written)


def test_the_rule_check_rejects_what_foxglove_rejects():
    bad = {
        "type": "object",
        "properties": {
            "header": {"$ref": "#/$defs/Header"},
            "maybe": {"anyOf": [{"type": "string"}, {"type": "null"}]},
            "kind": {"enum": ["a", "b"]},
            "both": {"type": ["string", "null"]},
            "params": {"type": "object"},
            "level": {"oneOf": [{"const": 1}, {"const": 2}]},
        },
    }
    found = "\n".join(problems(bad))
    for field in ("header", "maybe", "kind", "both", "params"):
        assert f"$.{field}" in found, (field, found)
    assert "$.level" not in found
    assert problems({"type": "array", "items": {"type": "integer"}})


def test_flatten_inlines_references_and_types_enums():
    from nad.bus_schemas import SimTruth

    flat = json_schema(SimTruth)
    assert flat["properties"]["robot"]["properties"]["theta"] == {"type": "number"}
    assert flat["properties"]["grasped"]["type"] == "string"
    brick = flat["properties"]["bricks"]["items"]
    assert brick["properties"]["patch"]["type"] == "string"
    with pytest.raises(ValueError, match="union"):
        flatten(
            {
                "type": "object",
                "properties": {"x": {"anyOf": [{"type": "string"}, {"type": "integer"}]}},
            }
        )
