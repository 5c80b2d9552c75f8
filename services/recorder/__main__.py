"""``nad-recorder``: record every bus message into a Foxglove-readable MCAP file."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from services.recorder.node import add_arguments, build
from services.runtime.service import make_parser, run_service


def main(argv: Sequence[str] | None = None) -> int:
    parser = make_parser("nad-recorder", __doc__, time=False)
    add_arguments(parser)
    # Not its own lines onto the bus: stamped on the wall clock, they would sit far outside a
    # sim-time recording's timeline (they stay in its log file).
    return run_service("recorder", parser, build, argv, bus_log=False)


if __name__ == "__main__":
    sys.exit(main())
