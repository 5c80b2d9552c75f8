"""``nad org simulate`` (offline harness) and ``nad net check|plot`` (network files)."""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from typing import TYPE_CHECKING

from nad.services.organization import DEFAULT_NETWORK
from nad.services.organization.harness import TASKS, format_run, run_task
from nad.services.organization.scripted_world import STALLABLE
from nad.services.runtime.subcommands import add_command, add_group, load_or_report

if TYPE_CHECKING:  # the network module needs numpy: imported where used, so `nad` starts quickly
    from nad.services.organization.network import Network


def register(subparsers: argparse._SubParsersAction) -> None:
    org = add_group(
        subparsers, "org", "organization service tools", "The organization core offline (no bus)."
    )
    sim = add_command(org, "simulate", _simulate)
    sim.add_argument(
        "--task",
        required=True,
        choices=sorted(TASKS),
        help="; ".join(f"{k}: {t.description}" for k, t in TASKS.items()),
    )
    sim.add_argument("--steps", type=int, default=900, help="maximum number of steps (default 900)")
    sim.add_argument(
        "--plot", metavar="DIR", help="write motivation / activation time courses (PNG) here"
    )
    sim.add_argument(
        "--network", default=str(DEFAULT_NETWORK), help="network file (default: khepera.toml)"
    )
    sim.add_argument("--seed", type=int, default=None, help="noise seed (default: the network's)")
    sim.add_argument(
        "--stall",
        action="append",
        default=[],
        choices=STALLABLE,
        help="an event that never happens in the world (repeatable)",
    )

    net = add_group(subparsers, "net", "network file tools", "Network files (TOML): check, draw.")
    add_command(net, "check", _check).add_argument("file", help="network TOML file")
    plot = add_command(net, "plot", _plot)
    plot.add_argument("file", help="network TOML file")
    plot.add_argument("--out", required=True, help="output PNG path")


def _load(path: str) -> Network | None:
    from nad.services.organization.network import NetworkError, load_network

    return load_or_report(load_network, path, NetworkError, "error")


def _simulate(args: argparse.Namespace) -> int:
    """run the organization core against a scripted world (tasks of the paper)

    Run the core against a scripted abstract world (no physics) and print the motor sequence
    (step, neuron number, label, on/off) and whether the goal was reached. Exit code 0 when the
    goal was reached, 1 otherwise."""
    net = _load(args.network)
    if net is None:
        return 2
    if args.steps < 1:
        print("error: --steps must be >= 1", file=sys.stderr)
        return 2
    from nad.services.organization.core import OrganizationCore

    core = OrganizationCore(net, seed=args.seed)
    try:
        run = run_task(args.task, args.steps, core=core, stall=frozenset(args.stall))
    except ValueError as err:  # the task's goal is not in this network
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(format_run(run))
    if args.plot:
        from nad.services.organization.plots import run_figures

        for path in run_figures(run.u, run.m, args.task, args.plot):
            print(f"wrote {path}")
    return 0 if run.reached_step is not None else 1


def summary(net: Network) -> str:
    from nad.services.organization.goals import GoalBook
    from nad.services.organization.network import CATEGORIES

    counts = Counter(net.categories)
    off_a = net.A.nnz - int((net.A.diagonal() != 0).sum())
    lines = [
        f"network {net.name!r}: {net.n} neurons, sha256 {net.sha256[:16]}",
        "neurons: " + ", ".join(f"{c} {counts.get(c, 0)}" for c in CATEGORIES),
        f"couplings: AND {off_a}, OR {net.H.nnz}, inhibition {net.gamma.nnz}, "
        f"self-excitation {int((net.A.diagonal() != 0).sum())}, goal sources {int((net.M > 0).sum())}",
        f"stimulus rules {len(net.stimuli)}, motor bindings {len(net.bindings)}",
        f"parameters: tau {net.params.tau}, dt {net.params.dt}, h {net.params.h}, "
        f"c_mot {net.params.c_mot}, beta {net.params.beta}, noise {net.params.noise}",
        f"goals ({len(net.goals)}):",
    ]
    book = GoalBook(net)
    lines += [f"  {book.signature(name)}" for name in book.names()]
    return "\n".join(lines)


def _check(args: argparse.Namespace) -> int:
    """compile a network file and print a summary

    Compile and validate a network file; print neurons per category, couplings and goals. Exit
    code 2 on an invalid file."""
    net = _load(args.file)
    if net is None:
        return 2
    print(summary(net))
    print("ok")
    return 0


def _plot(args: argparse.Namespace) -> int:
    """draw the combined colour-coded coupling matrix (Fig. 3)"""
    net = _load(args.file)
    if net is None:
        return 2
    from nad.services.organization.plots import matrix_figure

    print(f"wrote {matrix_figure(net, args.out)}")
    return 0
