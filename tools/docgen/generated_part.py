"""A generated part of a Markdown file, between two marker lines: written, checked, printed.

The README tables that come from code (the bus's keys and messages, the dataflow) are kept in
their files between markers; ``--write`` rewrites that part, ``--check`` (and the tests) fail
when it differs from what the code gives.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class GeneratedPart:
    """A generated section of a committed file between two markers, which a tool rewrites and a test
    checks is current."""

    path: Path
    begin: str
    end: str
    tool: str  # the module that makes it, for the messages

    def current(self) -> str:
        """The part as committed, markers included (empty when the markers are missing)."""
        text = self.path.read_text()
        if self.begin not in text or self.end not in text:
            return ""
        return self.begin + text.split(self.begin, 1)[1].split(self.end, 1)[0] + self.end + "\n"

    def write(self, generated: str) -> bool:
        text = self.path.read_text()
        if self.begin not in text or self.end not in text:
            return False
        head, rest = text.split(self.begin, 1)
        self.path.write_text(head + generated.rstrip("\n") + rest.split(self.end, 1)[1])
        return True

    def main(
        self, generate: Callable[[], str], description: str, argv: list[str] | None = None
    ) -> int:
        p = argparse.ArgumentParser(prog=f"python -m {self.tool}", description=description)
        mode = p.add_mutually_exclusive_group()
        mode.add_argument(
            "--write", action="store_true", help=f"rewrite the generated part of {self.path.name}"
        )
        mode.add_argument(
            "--check", action="store_true", help=f"exit 1 if {self.path.name} differs"
        )
        args = p.parse_args(argv)
        text = generate()
        if args.write:
            if not self.write(text):
                print(
                    f"{self.path}: markers missing; put {self.begin!r} and {self.end!r} where the part goes",
                    file=sys.stderr,
                )
                return 1
            return 0
        if args.check:
            if self.current() != text:
                print(
                    f"{self.path} is out of date: run python -m {self.tool} --write",
                    file=sys.stderr,
                )
                return 1
            return 0
        print(text, end="")
        return 0
