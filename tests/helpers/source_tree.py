"""The installed package's source files, each parsed once a session for the tests that read the
code's shape (tests/test_structure.py, the dataflow's no-second-copy check)."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PACKAGE_DIRS = ("bus_schemas", "services", "sim", "tools")


@functools.cache
def parsed(path: Path) -> ast.Module:
    """The file's syntax tree (read and parsed at its first use)."""
    return ast.parse(path.read_text(encoding="utf-8"))


@functools.cache
def package_sources() -> tuple[Path, ...]:
    """Every Python file of the installed package's folders, in order."""
    return tuple(sorted(p for d in PACKAGE_DIRS for p in (REPO / d).rglob("*.py")))
