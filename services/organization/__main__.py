"""``nad-organization``: the two-layer neural dynamics as a bus service."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from services.organization.node import add_arguments, build
from services.runtime.service import make_parser, run_service


def main(argv: Sequence[str] | None = None) -> int:
    parser = make_parser("nad-organization", __doc__)
    add_arguments(parser)
    return run_service("organization", parser, build, argv)


if __name__ == "__main__":
    sys.exit(main())
