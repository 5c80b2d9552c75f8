"""``nad-motion``: dynamical-systems motion control (heading, path velocity, arm, gripper)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from services.motion.node import add_arguments, build
from services.runtime.service import make_parser, run_service


def main(argv: Sequence[str] | None = None) -> int:
    parser = make_parser("nad-motion", __doc__)
    add_arguments(parser)
    return run_service("motion", parser, build, argv)


if __name__ == "__main__":
    sys.exit(main())
