"""Key patterns for replay filters: zenoh-style globs or plain prefixes.

Keys are chunks separated by ``/``. In a pattern, a chunk ``*`` matches exactly one chunk and
``**`` matches zero or more chunks; ``*`` inside a chunk (``cam*``) is not supported. A pattern
without wildcards is a prefix that ends on a chunk boundary: ``nad/khepera`` matches
``nad/khepera`` and ``nad/khepera/sensors/proximity`` but not ``nad/khepera2/...``.
"""

from __future__ import annotations

import functools


class KeyPattern:
    __slots__ = ("text", "_chunks", "_glob")

    def __init__(self, text: str):
        cleaned = text.strip().strip("/")
        if not cleaned:
            raise ValueError(f"key pattern {text!r} is empty")
        chunks = tuple(cleaned.split("/"))
        for chunk in chunks:
            if not chunk:
                raise ValueError(f"key pattern {text!r} has an empty chunk ('//')")
            if "*" in chunk and chunk not in ("*", "**"):
                raise ValueError(
                    f"key pattern {text!r}: chunk {chunk!r} mixes '*' with text; "
                    "use '*' (one chunk) or '**' (any number of chunks) as a whole chunk")
        self.text = text
        self._chunks = chunks
        self._glob = any(c in ("*", "**") for c in chunks)

    def matches(self, key: str) -> bool:
        parts = tuple(key.split("/"))
        if not self._glob:
            n = len(self._chunks)
            return parts[:n] == self._chunks
        return _glob_match(self._chunks, parts)

    def __repr__(self) -> str:
        return f"KeyPattern({self.text!r})"


def _glob_match(pattern: tuple[str, ...], parts: tuple[str, ...]) -> bool:
    @functools.cache
    def match(i: int, j: int) -> bool:
        if i == len(pattern):
            return j == len(parts)
        chunk = pattern[i]
        if chunk == "**":
            return match(i + 1, j) or (j < len(parts) and match(i, j + 1))
        if j == len(parts):
            return False
        if chunk == "*":
            return parts[j] != "" and match(i + 1, j + 1)
        return chunk == parts[j] and match(i + 1, j + 1)

    return match(0, 0)


class KeyFilter:
    """include (any matches; empty = everything) minus exclude (any matches). Cached per key."""

    def __init__(self, include: tuple[str, ...] | list[str] = (),
                 exclude: tuple[str, ...] | list[str] = ()):
        self.include = [KeyPattern(p) for p in include]
        self.exclude = [KeyPattern(p) for p in exclude]
        self._cache: dict[str, bool] = {}

    def __call__(self, key: str) -> bool:
        hit = self._cache.get(key)
        if hit is None:
            included = not self.include or any(p.matches(key) for p in self.include)
            hit = included and not any(p.matches(key) for p in self.exclude)
            self._cache[key] = hit
        return hit
