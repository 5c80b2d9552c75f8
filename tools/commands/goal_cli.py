"""``nad goal``: set or cancel the organization's goal (a request with a reply)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nad.bus_schemas import GoalRequest
from nad.services.runtime.pairs import parse_pairs
from nad.tools.commands.cli_node import open_cli_node


def goal_params(args) -> dict[str, str]:
    params = {}
    for name in ("object", "ground"):
        value = getattr(args, name, None)
        if value:
            params[name] = value
    params.update(parse_pairs(getattr(args, "param", None), "--param"))
    return params


def add_goal_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--object", help="object colour parameter (red, green, blue, any)")
    p.add_argument("--ground", help="ground colour parameter (lightgreen, lightblue, lightyellow)")
    p.add_argument(
        "--param", action="append", metavar="NAME=VALUE", help="other goal parameter, repeatable"
    )


def add_network_argument(p: argparse.ArgumentParser) -> None:
    """``--network``: the organization's network file of a run (``nad run``, ``nad eval``)."""
    p.add_argument(
        "--network", type=Path, help="organization network file (default: the Khepera network)"
    )


def cmd_goal(args) -> int:
    try:
        params = goal_params(args)
    except ValueError as err:
        print(f"nad goal: error: {err}", file=sys.stderr)
        return 2
    if args.goal == "cancel":
        req = GoalRequest(action="cancel")
    else:
        req = GoalRequest(action="set", goal=args.goal, params=params)
    node = open_cli_node(args)
    if node is None:
        return 3
    try:
        reply = node.request("org/goal", req, timeout_s=args.timeout)
    except (TimeoutError, RuntimeError) as err:
        print(f"nad goal: {err}", file=sys.stderr)
        return 1
    finally:
        node.close()
    print(("accepted: " if reply.accepted else "rejected: ") + reply.message)
    return 0 if reply.accepted else 1


def register(sub: argparse._SubParsersAction) -> None:
    from nad.services.runtime.config import add_bus_arguments

    p = sub.add_parser(
        "goal", help="set a goal (e.g. deliver --object green --ground lightblue) or 'cancel'"
    )
    add_bus_arguments(p)
    p.add_argument("goal", help="goal name, or 'cancel'")
    add_goal_arguments(p)
    p.add_argument("--timeout", type=float, default=3.0, metavar="S")
    p.set_defaults(func=cmd_goal)
