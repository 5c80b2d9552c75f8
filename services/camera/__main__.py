"""``nad-camera``: a camera, video file or stream as the robot's camera on the bus."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from services.camera.node import add_arguments, build
from services.runtime.service import make_parser, run_service


def main(argv: Sequence[str] | None = None) -> int:
    parser = make_parser("nad-camera", __doc__, time=False)
    add_arguments(parser)
    return run_service("camera", parser, build, argv)


if __name__ == "__main__":
    sys.exit(main())
