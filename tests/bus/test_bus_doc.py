"""bus_schemas/README.md documents every key and every field, generated from the code."""

from __future__ import annotations

import msgspec
import pytest

from nad import bus_schemas
from nad.bus_schemas.registry import TOPICS
from nad.tools.docgen import bus_doc


def test_the_committed_readme_is_the_generated_one():
    assert bus_doc.current() == bus_doc.generate(), (
        "run: python -m nad.tools.docgen.bus_doc --write"
    )


def test_every_key_and_every_field_of_every_message_is_in_it():
    text = bus_doc.generate()
    types = [bus_schemas.Header]
    for t in TOPICS:
        assert f"`{t.key('<robot>')}`" in text
        for cls in (t.type, t.reply_type):
            if cls is not None:
                types.append(cls)
                bus_doc._nested(cls, types)
    for cls in types:
        assert f"#### {cls.__name__}\n" in text
        for f in msgspec.inspect.type_info(cls).fields:
            assert f"| `{f.name}` |" in text, f"{cls.__name__}.{f.name}"
    # the fields an independent subscriber once missed
    for needle in (
        "| `hfov` |",
        "| `vfov` |",
        "| `kind` |",
        "| `image_stamp` |",
        "| `heading_rate` |",
        "| `speed` |",
        "| `action` | string: `cancel` \\| `set` | required |",
        "nad/alive/-/router/<zid>",
        "| `contacts` |",
    ):
        assert needle in text, needle


def test_field_meanings_come_from_the_docstring_and_a_missing_one_is_an_error():
    class Sample(msgspec.Struct):
        """A sample.

        a, b: two numbers
              on two lines.
        c:    a word.
        """

        a: int
        b: float
        c: str
        d: bool = False

    assert bus_doc.field_docs(Sample) == {
        "a": "two numbers on two lines.",
        "b": "two numbers on two lines.",
        "c": "a word.",
    }
    with pytest.raises(ValueError, match="Sample.d has no meaning"):
        bus_doc.struct_table(Sample)
