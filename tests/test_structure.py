"""The code's shape, kept: one name for one thing (no two public classes of the installed package
share a name, and no two modules do, but for the parts every service folder has, services/README.md,
and the few below), a docstring on every public class, no function over 60 lines outside bench/."""

from __future__ import annotations

import ast
import os
from collections import defaultdict
from pathlib import Path

from tests.helpers.source_tree import REPO, nodes, package_sources, parsed

SCHEME = {"__init__", "__main__", "cli", "node", "core", "config", "settings"}
# The same name in two layers for the same subject: bus_schemas names its modules by what their
# messages and constants describe (the robot, the world), the simulator its models of them; and
# each package's own geometry helpers and exceptions, imported by their package's path.
SHARED_MODULE_NAMES = {
    "robot": {"bus_schemas/robot.py", "sim/robot.py"},
    "world": {"bus_schemas/world.py", "sim/world.py"},
    "geometry": {"services/foxglove/geometry.py", "services/vision/geometry.py", "sim/geometry.py"},
    "errors": {"services/bridge/protocol/errors.py", "services/recorder/errors.py"},
    # the scene memory's message and motion's model of the memory it describes
    "scene_memory": {"bus_schemas/scene_memory.py", "services/motion/scene_memory.py"},
}


MAX_FUNCTION_LINES = 60


def _sources() -> tuple[Path, ...]:
    return package_sources()


def test_no_two_public_classes_share_a_name():
    where: dict[str, list[str]] = defaultdict(list)
    for path in _sources():
        for node in parsed(path).body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                where[node.name].append(str(path.relative_to(REPO)))
    assert {name: files for name, files in where.items() if len(files) > 1} == {}


def test_no_two_modules_share_a_name_but_the_scheme_and_the_listed_ones():
    where: dict[str, set[str]] = defaultdict(set)
    for path in _sources():
        if path.stem not in SCHEME:
            where[path.stem].add(str(path.relative_to(REPO)))
    shared = {name: files for name, files in where.items() if len(files) > 1}
    assert shared == SHARED_MODULE_NAMES


def test_every_public_class_has_a_docstring():
    missing = [
        f"{path.relative_to(REPO)}:{node.lineno} {node.name}"
        for path in _sources()
        for node in nodes(path)
        if isinstance(node, ast.ClassDef)
        and not node.name.startswith("_")
        and ast.get_docstring(node) is None
    ]
    assert missing == []


def test_no_function_over_60_lines_outside_bench():
    long = []
    for path in [*_sources(), *sorted((REPO / "tests").rglob("*.py"))]:
        for node in nodes(path):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(
                        f"{path.relative_to(REPO)}:{node.lineno} {node.name} ({lines} lines)"
                    )
    assert long == []


def test_no_file_holds_an_unresolved_merge_conflict():
    """A merge's conflict markers left in a committed text file (a README once kept them)."""
    texts = (".py", ".md", ".toml", ".yaml", ".yml", ".js", ".html", ".css", ".txt", ".cfg")
    skip = {".venv", ".git", "runs", "build", "node_modules", "__pycache__"}
    found = []
    for folder, dirs, files in os.walk(REPO):
        dirs[:] = [d for d in dirs if d not in skip]  # not into the venv: it holds thousands
        for path in (Path(folder) / f for f in files):
            if path.suffix not in texts:
                continue
            for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                if line.startswith(("<<<<<<< ", ">>>>>>> ")):
                    found.append(f"{path.relative_to(REPO)}:{n}")
    assert not found, found
