"""Hypothesis strategies for every registered bus type, derived from the msgspec type info."""

from __future__ import annotations

import msgspec
from hypothesis import strategies as st

_text = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_/", min_size=0, max_size=12)
_floats = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


def _strategy(info: msgspec.inspect.Type) -> st.SearchStrategy:
    mi = msgspec.inspect
    if isinstance(info, mi.IntType):
        return st.integers(0 if info.ge == 0 else -(2**40), 2**62)
    if isinstance(info, mi.FloatType):
        return _floats
    if isinstance(info, mi.BoolType):
        return st.booleans()
    if isinstance(info, mi.StrType):
        return _text
    if isinstance(info, mi.BytesType):
        return st.binary(max_size=64)
    if isinstance(info, mi.MemoryViewType):
        return st.binary(max_size=64).map(memoryview)
    if isinstance(info, mi.NoneType):
        return st.none()
    if isinstance(info, mi.LiteralType):
        return st.sampled_from(info.values)
    if isinstance(info, mi.UnionType):
        return st.one_of([_strategy(t) for t in info.types])
    if isinstance(info, mi.ListType):
        return st.lists(_strategy(info.item_type), max_size=6)
    if isinstance(info, mi.DictType):
        return st.dictionaries(_text, _strategy(info.value_type), max_size=3)
    if isinstance(info, mi.StructType):
        fields = {f.name: _strategy(f.type) for f in info.fields}
        return st.fixed_dictionaries(fields).map(lambda kw: info.cls(**kw))
    raise TypeError(f"no strategy for {info!r}")


def example_of(ty: type) -> st.SearchStrategy:
    """Any valid instance of the message type ``ty``."""
    return _strategy(msgspec.inspect.type_info(ty))
