"""Test peer: publishes Proximity at a fixed rate as service ``toy`` until SIGTERM."""

from __future__ import annotations

import sys

from nad.bus_schemas import UNSTAMPED, Proximity
from nad.services.runtime import Node
from nad.services.runtime.log import setup_logging


def main() -> int:
    rate = float(sys.argv[1]) if len(sys.argv) > 1 else 50.0
    setup_logging("info")
    with Node("toy") as node:
        pub = node.publisher("sensors/proximity")
        node.every(
            1.0 / rate,
            lambda: pub.publish(
                Proximity(header=UNSTAMPED, values=[pub.seq % 1024] * 8, angles=[0.0] * 8)
            ),
        )
        node.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
