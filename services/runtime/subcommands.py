"""Shared parts of the services' offline ``nad`` subcommands (each service's ``cli.py``)."""

from __future__ import annotations

import argparse
import inspect
import sys
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")
P = TypeVar("P")


def add_group(
    subparsers: argparse._SubParsersAction, name: str, help: str, description: str
) -> argparse._SubParsersAction:
    """``nad NAME SUBCOMMAND``: the group's subparsers; ``nad NAME`` alone prints its help (exit 2)."""
    group = subparsers.add_parser(name, help=help, description=description)
    group.set_defaults(func=lambda args: (group.print_help(), 2)[1])
    return group.add_subparsers(dest=f"{name}_command", metavar="SUBCOMMAND")


def doc_parts(run: Callable[..., Any]) -> tuple[str, str]:
    """(help, description) of the command ``run`` carries out, from its docstring: the first
    paragraph, as one line, and the rest (the command's text is written once, with its code)."""
    paragraphs = inspect.cleandoc(run.__doc__ or "").split("\n\n")
    return " ".join(paragraphs[0].split()), "\n\n".join(paragraphs[1:])


def add_command(
    sub: argparse._SubParsersAction,
    name: str,
    run: Callable[[argparse.Namespace], int],
    help: str | None = None,
    **parser_options: Any,
) -> argparse.ArgumentParser:
    """``nad GROUP NAME``: a subcommand that ``run(args)`` carries out (its exit code); its help
    and description are ``run``'s docstring (:func:`doc_parts`) unless ``help`` is given."""
    if help is None:
        help, description = doc_parts(run)
        parser_options.setdefault("description", description or None)
    command = sub.add_parser(name, help=help, **parser_options)
    command.set_defaults(func=run)
    return command


def summary(doc: str | None) -> str:
    """A command's one-line help from its module's docstring, whose first line names the
    command in double backquotes, a colon, then what it does: that part, without the full stop."""
    first = ((doc or "").strip().splitlines() or [""])[0]
    head, colon, rest = first.partition("``: ")
    return (rest if colon else head).strip().rstrip(".")


def add_documented(
    sub: argparse._SubParsersAction,
    name: str,
    help: str,
    description: str | None,
    run: Callable[[argparse.Namespace], int] | None = None,
    **parser_options: Any,
) -> argparse.ArgumentParser:
    """``nad NAME``: a command whose description (often its module's docstring, with examples)
    ``--help`` prints as written; with ``run``, the command carries it out as :func:`add_command`."""
    command = sub.add_parser(
        name,
        help=help,
        description=description,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        **parser_options,
    )
    if run is not None:
        command.set_defaults(func=run)
    return command


def load_or_report(
    load: Callable[[P], T], path: P, error: type[Exception], prefix: str
) -> T | None:
    """``load(path)``, or None after printing its error as ``PREFIX: message`` on stderr."""
    try:
        return load(path)
    except error as err:
        print(f"{prefix}: {err}", file=sys.stderr)
        return None
