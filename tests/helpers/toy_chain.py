"""Test peer: one link of a three-node lockstep chain (see tests/bus/test_lockstep.py).

  clock + proximity(k) -> [a] -> odometry(k) -> [b] (+ proximity(k)) -> wheels(k)
  wheels(k) + odometry(k-1) -> [c] -> gripper(k)

Each link iterates a chaotic map over its inputs and its own state, so a skipped, repeated or
reordered tick changes every later output.
"""

from __future__ import annotations

import sys

from nad.bus_schemas import UNSTAMPED, GripperState, Odometry, WheelCommand
from nad.services.runtime import Node, TimeMode
from nad.services.runtime.log import setup_logging


def chaos(x: float, *inputs: float) -> float:
    y = x
    for v in inputs:
        y = 3.99 * ((y + v) % 1.0) * (1.0 - ((y + v) % 1.0))
    return y


def main() -> int:
    role = sys.argv[1]
    robot = sys.argv[2] if len(sys.argv) > 2 else "khepera"  # a run's own keys and tokens
    setup_logging("warning")
    state = {"x": 0.1234}
    with Node(
        f"toy_{role}", robot=robot, time_mode=TimeMode.LOCKSTEP, lockstep_timeout_s=30.0
    ) as node:
        if role == "a":
            out = node.publisher("sensors/odometry")

            def fire(tick, msgs):
                state["x"] = chaos(
                    state["x"], *(v / 1024 for v in msgs["sensors/proximity"].values)
                )
                out.publish(
                    Odometry(header=UNSTAMPED, left=state["x"], right=0.0, x=0.0, y=0.0, theta=0.0),
                    tick.stamp,
                )

            node.on_tick({"sensors/proximity": 0}, fire)
        elif role == "b":
            out = node.publisher("cmd/wheels")

            def fire(tick, msgs):
                state["x"] = chaos(
                    state["x"],
                    msgs["sensors/odometry"].left,
                    msgs["sensors/proximity"].values[0] / 1024,
                )
                out.publish(
                    WheelCommand(header=UNSTAMPED, left=state["x"], right=float(tick.index)),
                    tick.stamp,
                )

            node.on_tick({"sensors/odometry": 0, "sensors/proximity": 0}, fire)
        else:
            out = node.publisher("sensors/gripper")

            def fire(tick, msgs):
                prev = msgs["sensors/odometry"]
                state["x"] = chaos(state["x"], msgs["cmd/wheels"].left, prev.left if prev else 0.5)
                out.publish(
                    GripperState(
                        header=UNSTAMPED,
                        arm=state["x"],
                        opening=float(tick.index),
                        object_present=prev is None,
                    ),
                    tick.stamp,
                )

            node.on_tick({"cmd/wheels": 0, "sensors/odometry": 1}, fire)
        node.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
