"""JSON Schemas that Foxglove's JSON-Schema reader accepts, and a checker for its rules.

That reader (Foxglove Studio / Lichtblick) turns a schema into message fields and accepts only:
an object top level; objects with a ``properties`` map; every property with exactly one ``type``
of boolean, string (optionally ``"contentEncoding": "base64"``), number, integer, object
(recursively) or array whose ``items`` has one such type; or a ``oneOf`` of numeric ``const``s.
It follows no ``$ref`` and fails on ``anyOf``, type lists and an ``enum`` without a type.

:func:`flatten` rewrites msgspec's schema into that form: references inlined, an enum given its
type, ``X | None`` written as plain ``X`` (None is never sent: such fields are omitted when
unset, see the ``omit_defaults`` types), a dict as an object with no fixed properties.
"""

from __future__ import annotations

from typing import Any

SCALARS = ("boolean", "string", "number", "integer")
_ENUM_TYPES = {str: "string", int: "integer", float: "number", bool: "boolean"}


def flatten(schema: dict[str, Any]) -> dict[str, Any]:
    """The Foxglove-readable form of a msgspec JSON Schema (``$ref`` + ``$defs`` at the top)."""
    defs = schema.get("$defs", {})
    top = _node(schema, defs, "$", ())
    if "$schema" in schema:
        top = {"$schema": schema["$schema"], **top}
    return top


def _node(node: dict[str, Any], defs: dict, path: str, seen: tuple[str, ...]) -> dict[str, Any]:
    ref = node.get("$ref")
    if ref is not None:
        name = ref.rsplit("/", 1)[-1]
        if name in seen:
            raise ValueError(f"{path}: recursive type {name} cannot be flattened")
        extra = {k: v for k, v in node.items() if k not in ("$ref", "$defs", "$schema")}
        return {**_node(defs[name], defs, path, (*seen, name)), **extra}
    if "anyOf" in node:
        options = [o for o in node["anyOf"] if o.get("type") != "null"]
        if len(options) != 1:
            raise ValueError(
                f"{path}: a union of {len(options)} non-null types has no Foxglove form"
            )
        rest = {k: v for k, v in node.items() if k not in ("anyOf", "default")}
        return {**_node(options[0], defs, path, seen), **rest}
    out = {k: v for k, v in node.items() if k not in ("$defs", "$schema")}
    if "enum" in out and "type" not in out:
        kinds = {_ENUM_TYPES.get(type(v)) for v in out["enum"]}
        if len(kinds) != 1 or None in kinds:
            raise ValueError(f"{path}: enum {out['enum']} mixes types")
        out["type"] = kinds.pop()
    if out.get("type") == "object":
        props = out.get("properties", {})
        out["properties"] = {k: _node(v, defs, f"{path}.{k}", seen) for k, v in props.items()}
        if isinstance(out.get("additionalProperties"), dict):
            out["additionalProperties"] = _node(
                out["additionalProperties"], defs, path + ".*", seen
            )
    elif out.get("type") == "array" and isinstance(out.get("items"), dict):
        out["items"] = _node(out["items"], defs, path + "[]", seen)
    return out


def problems(schema: dict[str, Any]) -> list[str]:
    """Why Foxglove's JSON-Schema reader would reject ``schema`` (empty list: it accepts it)."""
    found: list[str] = []
    if schema.get("type") != "object":
        found.append('$: the top level needs "type": "object"')
    _check_object(schema, "$", found)
    return found


def _check_object(node: dict[str, Any], path: str, found: list[str]) -> None:
    props = node.get("properties")
    if not isinstance(props, dict):
        found.append(f"{path}: an object needs a properties map")
        return
    for name, prop in props.items():
        _check_field(prop, f"{path}.{name}", found, in_array=False)


def _check_field(prop: Any, path: str, found: list[str], in_array: bool) -> None:
    if not isinstance(prop, dict):
        found.append(f"{path}: not a schema")
        return
    for word in ("$ref", "anyOf", "allOf"):
        if word in prop:
            found.append(f"{path}: {word} is not followed")
            return
    if "oneOf" in prop and not in_array:
        options = prop["oneOf"]
        if not (
            isinstance(options, list)
            and options
            and all(
                isinstance(o, dict)
                and isinstance(o.get("const"), int | float)
                and not isinstance(o.get("const"), bool)
                for o in options
            )
        ):
            found.append(f"{path}: oneOf is read only as a list of numeric consts")
        return
    kind = prop.get("type")
    if not isinstance(kind, str):
        found.append(f"{path}: needs exactly one type, has {kind!r}")
        return
    if kind in SCALARS:
        enc = prop.get("contentEncoding")
        if enc is not None and not (kind == "string" and enc == "base64"):
            found.append(f"{path}: contentEncoding {enc!r} is not read")
    elif kind == "object":
        _check_object(prop, path, found)
    elif kind == "array" and not in_array:
        items = prop.get("items")
        if not isinstance(items, dict):
            found.append(f"{path}: an array needs one items schema")
        else:
            _check_field(items, path + "[]", found, in_array=True)
    else:
        found.append(f"{path}: type {kind!r} is not read here")
