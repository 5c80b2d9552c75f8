"""What ``nad run`` watches on the bus and what it prints at the end: the behavioral sequence,
the goals, the ground truth of the last goal, restarts, dropped input and the recorder's loss."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from nad.bus_schemas import Behaviors, GoalStatus, OrgState, SimTruth
from nad.bus_schemas.robot import CONTROL_TICK
from nad.services.runtime.drops import dropped_counts
from nad.services.runtime.tick_driver import COMMANDS_LATE, LATE_TICK
from nad.tools.launch.processes import Launcher
from nad.tools.launch.run_goals import GoalHistory, GoalRecord


@dataclass
class RunWatch:
    """What the run monitor collects from the bus."""

    dt: float = CONTROL_TICK
    active: set[tuple[int, str]] = field(default_factory=set)
    events: list[tuple[int, str, int, str]] = field(
        default_factory=list
    )  # step, on/off, index, label
    goals: GoalHistory = field(default_factory=GoalHistory)
    truth: SimTruth | None = None
    first_truth: SimTruth | None = None
    poses: list[tuple[float, float, float]] = field(default_factory=list)
    brick_tracks: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    states: list[OrgState] = field(default_factory=list)
    colors: tuple[str | None, str | None] = (None, None)  # the organization's target / ground
    last_step: int = -1

    def on_behaviors(self, msg: Behaviors, _key: str) -> None:
        now = {(a.index, a.label) for a in msg.active}
        for idx, label in sorted(now - self.active):
            self.events.append((msg.step, "on", idx, label))
        for idx, label in sorted(self.active - now):
            self.events.append((msg.step, "off", idx, label))
        self.active = now
        self.last_step = msg.step
        self.goals.on_step(msg.step)
        self.colors = (msg.target_color, msg.ground_color)

    def on_goal(self, msg: GoalStatus, _key: str) -> None:
        self.goals.on_status(msg)

    def on_truth(self, msg: SimTruth, _key: str) -> None:
        if self.first_truth is None:
            self.first_truth = msg
        self.truth = msg
        self.poses.append((msg.robot.x, msg.robot.y, msg.robot.theta))
        for b in msg.bricks:
            self.brick_tracks.setdefault(b.name, []).append((b.pose.x, b.pose.y))

    def on_state(self, msg: OrgState, _key: str) -> None:
        self.states.append(msg)


def sequence_lines(watch: RunWatch) -> list[str]:
    lines = [f"{'time/s':>8} {'step':>6}  {'':3} {'no.':>4}  label"]
    for step, what, idx, label in watch.events:
        lines.append(f"{step * watch.dt:8.2f} {step:6d}  {what:3} {idx:4d}  {label}")
    return lines


@dataclass(frozen=True)
class Outcome:
    """The last goal judged by the ground truth (tools.evaluation.judge): ``ok`` only if the
    organization also said it reached that goal and no cancel followed."""

    ok: bool
    bricks: list[dict]  # name, color, x, y (m), where
    goal: str | None = None
    truth_agrees: bool | None = None  # None: no goal, or no ground truth
    reason: str = ""

    def lines(self) -> list[str]:
        if self.reason == "no ground truth received":
            return [self.reason]
        rows = [
            f"  {b['name']} ({b['color']}) at x={b['x']:.3f} y={b['y']:.3f} m, {b['where']}"
            for b in self.bricks
        ]
        if self.goal is None:
            return [*rows, "  no goal was set"]
        return [*rows, f"  {self.goal}: {'yes' if self.truth_agrees else 'NO'}, {self.reason}"]


def outcome(watch: RunWatch, last: GoalRecord | None, scenario: str) -> Outcome:
    from nad.sim.scenario import load_scenario
    from nad.tools.evaluation.judge import Evidence, judge, patches_of

    truth = watch.truth
    if truth is None:
        return Outcome(False, [], reason="no ground truth received")
    bricks = [
        {
            "name": b.name,
            "color": b.color,
            "x": b.pose.x,
            "y": b.pose.y,
            "where": "in the gripper"
            if b.grasped
            else (f"inside {b.patch}" if b.patch else "on the floor"),
        }
        for b in truth.bricks
    ]
    if last is None:
        return Outcome(False, bricks)
    verdict = judge(
        last.goal, Evidence(truth, last.params, patches_of(load_scenario(scenario)), *watch.colors)
    )
    standing = last.end == "reached" and watch.goals.cancelled_step is None
    return Outcome(standing and verdict.ok, bricks, last.goal, verdict.ok, verdict.reason)


def health(launcher: Launcher) -> dict[str, dict]:
    """Every service's dropped input (from its close line) and lockstep ticks that waited in vain."""
    out = {}
    for name in launcher.names():
        if name == "router":
            continue
        text = launcher.log_text(name)
        late = sum(1 for ln in text.splitlines() if LATE_TICK in ln or COMMANDS_LATE in ln)
        out[name] = {
            **dropped_counts(text),
            "late_ticks": late,
            "reported": launcher.clean_exits(name),
        }
    return out


def recorder_loss(launcher: Launcher) -> str:
    loss = [
        ln
        for ln in launcher.log_text("recorder").splitlines()
        if ln.startswith(("recorded ", "total: missing"))
    ]
    return "; ".join(loss) if loss else "no loss summary (it did not finish)"


def health_lines(launcher: Launcher) -> list[str]:
    """Every service's dropped input and the recorder's loss line."""
    lines = [
        "\ndropped input (malformed / oversize / inbox overflow / handler errors); "
        "lockstep ticks that waited in vain"
    ]
    for name, c in health(launcher).items():
        note = "" if c["reported"] else "  (a killed run of it could not report its counts)"
        lines.append(
            f"  {name:<13} {c['malformed']} / {c['oversize']} / {c['inbox_overflow']} / "
            f"{c['handler_errors']}; {c['late_ticks']}{note}"
        )
    lines.append("recorder: " + recorder_loss(launcher))
    return lines


def recording_lines(out: Path) -> list[str]:
    """The run's recording files; more than one when the recorder was restarted."""
    files = sorted(out.glob("run*.mcap"), key=lambda p: (len(p.name), p.name))
    if len(files) < 2:
        return []
    # only then: the reader's imports (mcap, zstandard) took 0.3-0.5 s of every run's end
    from nad.services.recorder.reader import info

    lines = [
        "recordings (the recorder was restarted; a file's first seq > 0 marks the hole before it)"
    ]
    for path in files:
        try:
            unfinished = any(f.truncated for f in info(path, split_set=False).files)
        except (OSError, ValueError) as err:
            lines.append(f"  {path.name}: unreadable ({err})")
            continue
        note = f"  unfinished (killed): nad recover {path}" if unfinished else ""
        lines.append(f"  {path.name}{note}")
    return lines


def verdict_line(watch: RunWatch, last: GoalRecord | None, ok: bool, outcome: str) -> str:
    """The last goal's end, which the exit code follows."""
    if watch.goals.cancelled_step is not None:
        return f"cancelled at step {watch.goals.cancelled_step}: the run ended with no goal"
    if last is None:
        return f"no goal was set ({outcome})"
    if last.end == "reached":
        return f"goal {last.goal} reached at step {last.end_step} ({last.end_time:.2f} s)" + (
            "" if ok else ", but the ground truth disagrees"
        )
    if last.end == "failed":
        return f"goal {last.goal} FAILED at step {last.end_step}: {last.reason}"
    return f"goal {last.goal} NOT reached ({outcome})"


def goal_records(watch: RunWatch) -> list[dict]:
    return [
        {
            "goal": r.goal,
            "params": r.params,
            "set_step": r.set_step,
            "set_time": r.set_time,
            "end": r.end,
            "end_step": r.end_step,
            "end_time": r.end_time,
            "reason": r.reason,
            "regenerations": r.regenerations,
            "organization_restarts": r.restarts,
            "withdrawn_step": r.withdrawn_step,
        }
        for r in watch.goals.records
    ]


def sequence(watch: RunWatch) -> list[dict]:
    return [
        {"step": step, "time": step * watch.dt, "event": what, "neuron": idx, "label": label}
        for step, what, idx, label in watch.events
    ]
