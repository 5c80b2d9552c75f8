"""Test peer: a typed node that prints every valid message it receives as one JSON line.

It also answers GoalRequests by echoing them back in the GoalReply's message.
"""

from __future__ import annotations

import json
import sys

import msgspec

from nad.bus_schemas import TOPICS, GoalReply, encode
from nad.services.runtime import Node
from nad.services.runtime.log import setup_logging


def main() -> int:
    setup_logging("info")
    with Node("listener", bus_log=False) as node:  # its own log lines would be traffic too

        def on_msg(msg, key):
            print(json.dumps({"key": key, "msg": msgspec.to_builtins(msg)}), flush=True)

        for t in TOPICS:
            if t.query:
                node.queryable(
                    t.suffix, lambda req: GoalReply(accepted=True, message=encode(req).decode())
                )
            else:
                node.subscribe(t.suffix, on_msg)
        node.every(
            0.5,
            lambda: print(
                json.dumps({"malformed": dict(node.drops.malformed)}), file=sys.stderr, flush=True
            ),
        )
        node.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
