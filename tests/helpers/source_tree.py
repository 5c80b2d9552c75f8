"""The installed package's source files, each parsed and walked once a session for the tests that
read the code's shape (tests/test_structure.py, the dataflow's no-second-copy check, the robot
constants' once-only check).

The trees live for the session, and a full garbage collection walks every live object: they are
built with the collector off and then frozen out of its view (gc.freeze), which keeps each later
collection of the session as cheap as before they were built.
"""

from __future__ import annotations

import ast
import functools
import gc
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGE_DIRS = ("bus_schemas", "services", "sim", "tools")


@contextmanager
def _uncollected() -> Iterator[None]:
    """Objects made meanwhile are kept for the session: no collection looks for garbage among
    them while they are made, nor after (they are frozen)."""
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if was_on:
            gc.enable()


@functools.cache
def parsed(path: Path) -> ast.Module:
    """The file's syntax tree (read and parsed at its first use)."""
    with _uncollected():
        return ast.parse(path.read_text(encoding="utf-8"))


@functools.cache
def nodes(path: Path) -> tuple[ast.AST, ...]:
    """Every node of the file's syntax tree, in ``ast.walk``'s order (walked at its first use)."""
    tree = parsed(path)
    with _uncollected():
        return tuple(ast.walk(tree))


@functools.cache
def package_sources() -> tuple[Path, ...]:
    """Every Python file of the installed package's folders, in order."""
    return tuple(sorted(p for d in PACKAGE_DIRS for p in (REPO / d).rglob("*.py")))
