"""The organization node: steps the neural dynamics once per tick and publishes what it decided.

Inputs (lockstep lag): sensors/gripper (0), vision/detections (0), sensors/proximity (0),
motion/state (1: motion answers the behaviors of the same tick, so its state arrives one tick
later). Outputs: org/state, org/behaviors, org/goal/status; answers org/goal requests.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from nad.bus_schemas import UNSTAMPED, ActiveBehavior, Behaviors, GoalRequest, OrgState
from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.dataflow import inputs
from nad.services.organization import DEFAULT_NETWORK
from nad.services.organization.core import OrganizationCore, StepResult
from nad.services.organization.goals import GoalBook, GoalError
from nad.services.organization.network import Network, load_network
from nad.services.organization.script import ScriptEntry, ScriptRunner, load_script
from nad.services.runtime import ServiceNode, Tick
from nad.services.runtime.pairs import parse_pairs
from nad.services.runtime.service_node import is_read

INPUTS = inputs("organization")  # the dataflow's declaration (nad.services.dataflow)


@dataclass(frozen=True)
class OrgSettings:
    """The organization service's checked options: the network, noise seed, start-up goal, goal
    script and tick period."""

    network: Network
    seed: int | None = None
    goal: GoalRequest | None = None  # set at start
    script: tuple[ScriptEntry, ...] = ()
    script_skip: int = 0  # entries of the script that fired before a restart
    period_s: float = CONTROL_TICK


def checked(args: argparse.Namespace) -> OrgSettings:
    """The network, the goal and the goal script read and checked before the bus is opened."""
    network = load_network(args.network)
    goal = None
    if args.goal:
        goal = GoalRequest(
            action="set", goal=args.goal, params=parse_pairs(args.goal_param, "--goal-param")
        )
        try:
            GoalBook(network).resolve(goal.goal, dict(goal.params))
        except GoalError as err:
            raise ValueError(f"--goal: {err}") from None
    if args.goals_skip < 0:
        raise ValueError(f"--goals-skip {args.goals_skip}: must be >= 0")
    script = tuple(load_script(args.goals, network)) if args.goals else ()
    return OrgSettings(network, args.seed, goal, script, args.goals_skip, args.period)


def build(node: ServiceNode, settings: OrgSettings) -> None:
    core = OrganizationCore(settings.network, seed=settings.seed)
    state_pub = node.publisher("org/state")
    behaviors_pub = node.publisher("org/behaviors")
    status_pub = node.publisher("org/goal/status")

    if settings.goal is not None:
        reply = core.request(settings.goal)
        node.log.info(f"goal {reply.goal} {reply.params} set at start")

    def answer(req: GoalRequest):
        reply = core.request(req)
        node.log.info(
            ("accepted " if reply.accepted else "rejected ") + f"goal request: {reply.message}"
        )
        return reply

    node.queryable("org/goal", answer)
    script = (
        ScriptRunner(list(settings.script), next=settings.script_skip) if settings.script else None
    )

    def fire(tick: Tick, msgs: dict) -> None:
        if script is not None and not core.pending:  # one request per step: each one shows
            _run_script(node, core, script, tick)
        result = core.step(
            gripper=msgs["sensors/gripper"],
            detections=msgs["vision/detections"],
            motion=msgs["motion/state"],
            proximity=msgs["sensors/proximity"],
        )
        for ev in result.events:
            status_pub.publish(ev, tick.stamp)
            node.log.info(
                f"goal {ev.goal} {ev.state}" + (f": {ev.reason}" if ev.reason else ""),
                extra={"fields": {"step": ev.step}},
            )
        if script is not None:
            script.observe(result.u)
        if is_read(state_pub):  # observers only (recorder, console): in-process often none
            state_pub.publish(
                OrgState(
                    header=UNSTAMPED,
                    step=result.step,
                    u=result.u.tolist(),
                    m=result.m.tolist(),
                    network=core.network_hash,
                ),
                tick.stamp,
            )
        behaviors_pub.publish(_behaviors(result), tick.stamp)

    node.on_tick(INPUTS, fire, period_s=settings.period_s)


def _run_script(
    node: ServiceNode, core: OrganizationCore, script: ScriptRunner, tick: Tick
) -> None:
    """The goal script's request due now, if any, made."""
    # tick time, not the stamp: on the wall clock the stamp is the epoch
    req = script.due(core.step_count, tick.index * tick.dt)
    if req is not None:
        node.log.info(
            f"goal script: {core.request(req).message}", extra={"fields": {"step": core.step_count}}
        )


def _behaviors(result: StepResult) -> Behaviors:
    """The org/behaviors message of a step: the active behaviors and the goal's colours."""
    return Behaviors(
        header=UNSTAMPED,
        step=result.step,
        active=[ActiveBehavior(i, label, float(a)) for i, label, a in result.active],
        target_color=result.target_color,
        ground_color=result.ground_color,
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--network",
        type=Path,
        default=DEFAULT_NETWORK,
        help="network file (default: the shipped Khepera network of Table 1)",
    )
    parser.add_argument("--goal", help="goal to set at start, e.g. deliver")
    parser.add_argument(
        "--goal-param",
        action="append",
        metavar="NAME=VALUE",
        help="parameter of --goal, e.g. object=green (repeatable)",
    )
    parser.add_argument(
        "--goals",
        type=Path,
        metavar="FILE",
        help="goal script (TOML): goals set or cancelled at a step, a sim time or when "
        "a neuron goes on/off, applied after --goal (services/organization/script.py)",
    )
    parser.add_argument(
        "--goals-skip",
        type=int,
        default=0,
        metavar="N",
        help="start the goal script at entry N + 1: a restarted organization skips what "
        "fired before (nad run passes it; default 0)",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the tie-breaking noise (default: the network file's, so runs repeat exactly)",
    )
