"""``nad-ros2``: nad's bus as ROS 2 messages (CDR) for zenoh-bridge-ros2dds, and cmd_vel in."""

from __future__ import annotations

import sys

try:
    from nad.services.ros2 import node
except ModuleNotFoundError as err:  # rosbags comes with the ros2 extra
    if err.name != "rosbags":
        raise
    print(
        "nad-ros2: rosbags is missing; install the ros2 extra: pip install 'nad[ros2]'",
        file=sys.stderr,
    )
    sys.exit(2)
from nad.services.runtime.service import service_main

main = service_main("ros2", __doc__, node, time=False)

if __name__ == "__main__":
    sys.exit(main())
