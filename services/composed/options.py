"""The composed process's command line: the services' shared options once, each member's own
under its name (``--goal`` of the organization is ``--organization-goal``)."""

from __future__ import annotations

import argparse
import importlib
from types import ModuleType
from typing import Any

SEP = "__"  # member + SEP + dest: where a member's own option is parsed to
PROCESS_OPTIONS = ("composition", "with_robot")  # the composed process's own: no member's
# starts a robot's group of member options (several robots in one process, nad-robot --help)
WITH_ROBOT = "--with-robot"


def node_module(member: str) -> ModuleType:
    """The member service's node module (``add_arguments``, ``build``, maybe ``checked``)."""
    return importlib.import_module(f"nad.services.{member}.node")


def prefixed(member: str, argv: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """A member's own arguments as the composed process takes them: each ``--x`` as ``--member-x``."""
    return tuple(f"--{member}-{a[2:]}" if a.startswith("--") else a for a in argv)


class _Prefixed:
    """Stands in for the parser in a member's ``add_arguments``: each option under its prefix."""

    def __init__(
        self, group: argparse._ArgumentGroup | argparse._MutuallyExclusiveGroup, member: str
    ):
        self.group, self.member = group, member

    def add_mutually_exclusive_group(self, **kw: Any) -> _Prefixed:
        return _Prefixed(self.group.add_mutually_exclusive_group(**kw), self.member)  # type: ignore[arg-type]

    def add_argument(self, *flags: str, **kw: Any) -> argparse.Action:
        dest = kw.pop("dest", None) or next(f for f in flags if f.startswith("--"))[2:].replace(
            "-", "_"
        )
        if kw.get("action") not in ("store_true", "store_false", "count"):
            kw.setdefault("metavar", dest.upper())
        return self.group.add_argument(
            *prefixed(self.member, flags), dest=f"{self.member}{SEP}{dest}", **kw
        )


def add_member_arguments(parser: argparse.ArgumentParser, members: tuple[str, ...]) -> None:
    for member in members:
        node_module(member).add_arguments(_Prefixed(parser.add_argument_group(member), member))


def member_args(args: argparse.Namespace, member: str) -> argparse.Namespace:
    """The Namespace the member's own command line would give: the shared options and its own."""
    shared = {k: v for k, v in vars(args).items() if SEP not in k and k not in PROCESS_OPTIONS}
    own = {k.split(SEP, 1)[1]: v for k, v in vars(args).items() if k.startswith(member + SEP)}
    return argparse.Namespace(**{**shared, **own})  # its own option over a shared one of the name
