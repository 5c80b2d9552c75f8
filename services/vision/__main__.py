"""``nad-vision``: colour segmentation of the camera image into target and ground detections."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from services.runtime.service import make_parser, run_service
from services.vision.node import add_arguments, build


def main(argv: Sequence[str] | None = None) -> int:
    parser = make_parser("nad-vision", __doc__)
    add_arguments(parser)
    return run_service("vision", parser, build, argv)


if __name__ == "__main__":
    sys.exit(main())
