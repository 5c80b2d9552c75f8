"""One evaluation run: a goal on a scenario, in-process, to reached, failed or the timeout.

The organization's word (org/goal/status) and the ground truth (``judge``) are both recorded;
the outcome is ``success`` only when the organization said reached *and* the truth agrees.
"""

from __future__ import annotations

import functools
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path

from nad.bus_schemas import Behaviors, GoalStatus, SimTruth
from nad.bus_schemas.robot import CONTROL_TICK
from nad.tools.evaluation.judge import Evidence, Verdict, judge, patches_of

OUTCOMES = ("success", "false_success", "failed", "timeout", "error")


@dataclass
class RunResult:
    """One run's result: the outcome against the ground truth, what the organization said, the
    times, the trajectory and the bricks' final positions; ``as_row`` gives its CSV row."""

    scenario: str
    goal: str
    params: dict[str, str]
    outcome: str  # one of OUTCOMES
    reason: str  # the organization's failure reason, the truth's verdict, or the error
    said: str  # what the organization said last: reached | failed | active | none
    truth_ok: bool
    time_to_goal: float | None  # sim s from the start to the organization's "reached"
    sim_time: float
    wall_time: float
    trajectory: list[tuple[float, float]] = field(default_factory=list)
    bricks: dict[str, tuple[float, float]] = field(default_factory=dict)  # name -> final (x, y)
    cpu_time: float = 0.0  # CPU s of the run's thread (what a loaded host moves least)

    def as_row(self) -> dict:
        row = asdict(self)
        row.pop("trajectory")
        row.pop("bricks")
        row["params"] = " ".join(f"{k}={v}" for k, v in sorted(self.params.items()))
        return row


@dataclass
class _Watch:
    status: GoalStatus | None = None
    status_step: int | None = None
    reached_step: int | None = None
    truth: SimTruth | None = None
    behaviors: Behaviors | None = None
    trajectory: list[tuple[float, float]] = field(default_factory=list)

    def on_status(self, msg: GoalStatus, _key: str) -> None:
        if msg.state in ("reached", "failed") or self.status is None:
            self.status, self.status_step = msg, msg.step
        if msg.state == "reached" and self.reached_step is None:
            self.reached_step = msg.step

    def on_truth(self, msg: SimTruth, _key: str) -> None:
        self.truth = msg
        if msg.tick % 4 == 0:
            self.trajectory.append((round(msg.robot.x, 4), round(msg.robot.y, 4)))

    def on_behaviors(self, msg: Behaviors, _key: str) -> None:
        self.behaviors = msg


def scenario_params(scenario: str | Path) -> dict[str, str]:
    """The goal parameters a scenario file names for itself (its ``[task]`` table), if any."""
    from nad.sim.scenario import load_scenario

    task = getattr(load_scenario(str(scenario)), "task", None)
    return dict(task.params) if task is not None else {}


def params_the_goal_takes(
    own: dict[str, str], goal: str, network: str | Path | None = None
) -> dict[str, str]:
    """Those of a scenario's own parameters that ``goal`` takes (a scenario made for deliver
    names a ground too, which pick does not take). An unknown goal or a broken network keeps
    them all: the organization's own check then names the problem.

    Only the file's ``[goal.<name>] params`` are read, not the network compiled: ``nad run``,
    the supervisor, then never imports numpy and scipy (0.3-0.6 s of start-up, ~20 MB held)."""
    import tomllib

    from nad.services.organization import DEFAULT_NETWORK

    try:
        with open(network or DEFAULT_NETWORK, "rb") as f:
            entry = _goal_table(f.read()).get(goal)
    except (OSError, tomllib.TOMLDecodeError, AttributeError):
        return dict(own)
    # a goal without a params key takes none (raise_arm); only an unreadable entry keeps them
    taken = entry.get("params", []) if isinstance(entry, dict) else None
    if not isinstance(taken, list):
        return dict(own)
    return {k: v for k, v in own.items() if k in taken}


@functools.lru_cache(maxsize=8)
def _goal_table(raw: bytes) -> dict:
    """The ``[goal]`` table of a network file's contents, parsed once per process (every run
    of an evaluation asks, about the same file; read-only)."""
    import tomllib

    return tomllib.loads(raw.decode("utf-8")).get("goal", {})


def run_one(
    scenario: str | Path,
    goal: str,
    params: dict[str, str] | None = None,
    *,
    network: str | None = None,
    timeout: float = 180.0,
    settle: int = 10,
    tick: float = CONTROL_TICK,
    realism: str | None = None,
) -> RunResult:
    """Run ``goal`` on ``scenario``; ``params`` override the scenario's own ``[task]`` ones;
    ``realism`` (a profile name or path) the scenario's ``[realism]``."""
    wall0, cpu0 = time.monotonic(), time.thread_time()
    merged: dict[str, str] = {}
    try:
        merged = {
            **params_the_goal_takes(scenario_params(scenario), goal, network),
            **(params or {}),
        }
        result = _run(str(scenario), goal, merged, network, timeout, settle, tick, wall0, realism)
    except Exception as err:  # a broken scenario or network must not end a whole evaluation
        reason = f"{type(err).__name__}: {err}\n{traceback.format_exc(limit=3)}"
        result = error_result(str(scenario), goal, merged, reason, time.monotonic() - wall0)
    result.cpu_time = time.thread_time() - cpu0
    return result


def error_result(
    scenario: str, goal: str, params: dict[str, str], reason: str, wall: float = 0.0
) -> RunResult:
    """The result of a run that could not run (or not to its end): outcome error, ``reason``."""
    return RunResult(scenario, goal, params, "error", reason, "none", False, None, 0.0, wall)


def _run(
    scenario: str,
    goal: str,
    params: dict[str, str],
    network: str | None,
    timeout: float,
    settle: int,
    tick: float,
    wall0: float,
    realism: str | None = None,
) -> RunResult:
    from nad.tools.evaluation.inprocess import InProcessSystem

    system = InProcessSystem(scenario, goal, params, network=network, tick=tick, realism=realism)
    watch = _Watch()
    system.subscribe("org/goal/status", watch.on_status)
    system.subscribe("sim/truth", watch.on_truth)
    system.subscribe("org/behaviors", watch.on_behaviors)
    _step_until_settled(system, watch, round(timeout / tick), settle)
    said = watch.status.state if watch.status is not None else "none"
    beh = watch.behaviors
    truth = watch.truth
    if truth is None:  # the simulator publishes its truth every tick from the first
        raise RuntimeError(f"{scenario}: no sim/truth message in {system.ticks} ticks")
    verdict = judge(
        goal,
        Evidence(
            truth,
            params,
            patches_of(system.world.scenario),
            beh.target_color if beh else None,
            beh.ground_color if beh else None,
        ),
    )
    outcome, reason = _outcome(said, verdict, watch, timeout)
    reached = watch.reached_step
    bricks = {b.name: (round(b.pose.x, 4), round(b.pose.y, 4)) for b in truth.bricks}
    return RunResult(
        scenario,
        goal,
        params,
        outcome,
        reason,
        said,
        verdict.ok,
        None if reached is None else reached * tick,
        system.ticks * tick,
        time.monotonic() - wall0,
        watch.trajectory,
        bricks,
    )


def _step_until_settled(system, watch: _Watch, max_ticks: int, settle: int) -> None:
    """Step until the goal has been reached or failed ``settle`` ticks ago, or ``max_ticks``."""
    while system.ticks < max_ticks:
        system.step()
        st = watch.status
        done_at = watch.status_step
        if (
            st is not None
            and done_at is not None
            and st.state in ("reached", "failed")
            and system.ticks >= done_at + settle
        ):
            break


def _outcome(said: str, verdict: Verdict, watch: _Watch, timeout: float) -> tuple[str, str]:
    """(outcome, reason) of a run from what the organization said and the ground truth's verdict:
    a reached goal the truth does not confirm is a false success."""
    if said == "reached":
        return ("success" if verdict.ok else "false_success"), verdict.reason
    if said == "failed":
        return "failed", getattr(watch.status, "reason", "") or "failed"
    return "timeout", f"no outcome after {timeout:g} s; {verdict.reason}"
