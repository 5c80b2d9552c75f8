"""The ROS 2 message types nad speaks: the standard ones (ROS 2 Jazzy's definitions) plus nad's own
(``nad_msgs``, from the ``.msg`` files beside this module), and their CDR form.

rosbags (a pure-Python, well-kept ROS bag library) holds the type definitions and does the CDR
serialization, so nothing of CDR's alignment rules is written here.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

PACKAGE = "nad_msgs"
MSG_DIR = Path(__file__).with_name("msg")
# Jazzy: the current long-term-support release (sensor_msgs/Range has its `variance` field).
STORE = Stores.ROS2_JAZZY


def nad_types() -> list[str]:
    """The names of nad's own types, ``nad_msgs/msg/<File>``, one per shipped .msg file."""
    return [f"{PACKAGE}/msg/{p.stem}" for p in sorted(MSG_DIR.glob("*.msg"))]


@functools.cache
def typestore() -> Typestore:
    """Jazzy's types with nad_msgs registered."""
    store = get_typestore(STORE)
    found: dict[str, Any] = {}
    for path, name in zip(sorted(MSG_DIR.glob("*.msg")), nad_types(), strict=True):
        found.update(get_types_from_msg(path.read_text(), name))
    store.register(found)
    return store


def new(typename: str, **fields: Any) -> Any:
    """A message of ``typename`` (e.g. ``sensor_msgs/msg/Range``) with these fields."""
    return typestore().types[typename](**fields)


def zeroed(typename: str) -> Any:
    """A message of ``typename`` whose every field (each a plain number or flag) is 0 / False:
    ROS's "not set", e.g. a ``sensor_msgs/RegionOfInterest`` that is the whole image."""
    _constants, fields = typestore().fielddefs[typename]
    base_types = {name: desc[1][0] for name, desc in fields}  # desc: (BASE, (type, length))
    return new(typename, **{n: False if t == "bool" else 0 for n, t in base_types.items()})


def cdr(msg: Any) -> bytes:
    """``msg`` as CDR (little endian, with the 4-byte encapsulation header ROS 2 sends)."""
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


def from_cdr(data: bytes, typename: str) -> Any:
    return typestore().deserialize_cdr(data, typename)


@functools.cache
def msgdef(typename: str) -> str:
    """The ``ros2msg`` schema text of ``typename``: its definition and every type it uses, in the
    concatenated form rosbag2 stores in an MCAP schema record."""
    return typestore().generate_msgdef(typename, ros_version=2)[0]
