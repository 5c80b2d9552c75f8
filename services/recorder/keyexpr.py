"""Key patterns for replay and recording filters: Zenoh key expressions or plain prefixes.

Matching is Zenoh's own (``zenoh.KeyExpr.includes``): ``*`` matches exactly one chunk, ``**`` zero
or more, ``$*`` part of a chunk. A pattern without wildcards is a prefix that ends on a chunk
boundary: ``nad/khepera`` matches ``nad/khepera`` and ``nad/khepera/sensors/proximity`` but not
``nad/khepera2/...`` (it is matched as ``nad/khepera/**``).
"""

from __future__ import annotations

import zenoh


class KeyPattern:
    """A user's key pattern as a canonical Zenoh key expression (a bare prefix gets ``/**``);
    ``matches`` tests a key, and a bad pattern raises ValueError saying what is allowed."""

    __slots__ = ("text", "_expr")

    def __init__(self, text: str):
        cleaned = text.strip().strip("/")
        if not cleaned:
            raise ValueError(f"key pattern {text!r} is empty")
        if "*" not in cleaned:
            cleaned += "/**"
        try:
            self._expr = zenoh.KeyExpr.autocanonize(cleaned)
        except zenoh.ZError as exc:
            # Zenoh's message ends in a path into its Rust sources; keep only the reason.
            reason = str(exc).split(" at /", 1)[0]
            raise ValueError(
                f"key pattern {text!r} is not a key expression ({reason}); use '*' for one "
                "chunk, '**' for any number of chunks, '$*' inside a chunk"
            ) from None
        self.text = text

    def matches(self, key: str) -> bool:
        try:
            return self._expr.includes(zenoh.KeyExpr(key))
        except zenoh.ZError:  # not a valid key (a recording may hold anything): matches nothing
            return False

    def __repr__(self) -> str:
        return f"KeyPattern({self.text!r})"


class KeyFilter:
    """include (any matches; empty = everything) minus exclude (any matches). Cached per key."""

    def __init__(
        self, include: tuple[str, ...] | list[str] = (), exclude: tuple[str, ...] | list[str] = ()
    ):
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
