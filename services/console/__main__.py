"""``nad-console``: the operator console as a service of its own (see settings.py)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from nad.services.console.settings import make_parser
from nad.services.runtime.service import run_service


def main(argv: Sequence[str] | None = None) -> int:
    from nad.services.console.node import build, checked

    return run_service("console", make_parser(), build, argv, checked=checked)


if __name__ == "__main__":
    sys.exit(main())
