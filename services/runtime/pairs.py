"""``NAME=VALUE`` items of a command line (goal parameters, run metadata) -> a dict."""

from __future__ import annotations

from collections.abc import Iterable


def parse_pairs(items: Iterable[str] | None, option: str) -> dict[str, str]:
    """``{NAME: VALUE}`` of ``items``, split at the first ``=``, both sides stripped of blanks; a
    later NAME wins. An item without ``=`` or without a name raises ValueError naming ``option``."""
    pairs: dict[str, str] = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(
                f"{option} {item!r}: expected NAME=VALUE (a name, then '=', then the value)"
            )
        pairs[name.strip()] = value.strip()
    return pairs
