"""Offline harness: the core against the scripted world, for the paper's tasks 1A, 1B, 2A, 2B."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from nad.bus_schemas import GoalRequest, GoalStatus
from nad.services.organization.scripted_world import ScriptedWorld

if TYPE_CHECKING:  # the core needs numpy: imported where used, so `nad` (TASKS) starts quickly
    from nad.services.organization.core import OrganizationCore


@dataclass(frozen=True)
class Task:
    """A scripted-world task of the paper (1A, ...): the goal to set, its parameters and the world
    it starts in."""

    name: str
    goal: str
    params: dict[str, str]
    world: dict
    description: str


def _task(name: str, goal: str, obj: str, ground: str, world: dict, start: str) -> Task:
    params = {"object": obj, "ground": ground}
    return Task(name, goal, params, world, f"{goal} {obj} to {ground}; {start}")


# the scripted worlds the tasks start in
ARM_DOWN = {"arm": 1.0, "opening": 1.0}
RED_HELD_ARM_UP = {"arm": 0.0, "opening": 0.6, "held": "red"}
# (task, goal, object, ground, the world it starts in, that start in words)
TASKS: dict[str, Task] = {
    t.name: t
    for t in (
        _task("1A", "deliver", "green", "lightblue", ARM_DOWN, "empty gripper, arm down"),
        _task(
            "1B",
            "deliver",
            "green",
            "lightblue",
            RED_HELD_ARM_UP,
            "red brick in the gripper, arm up",
        ),
        _task("2A", "push", "blue", "lightyellow", ARM_DOWN, "arm down"),
        _task("2B", "deliver", "blue", "lightyellow", ARM_DOWN, "arm down"),
    )
}


@dataclass
class Transition:
    """A neuron switching on or off at a step."""

    step: int
    index: int
    label: str
    on: bool


@dataclass
class Run:
    """A finished task run in the scripted world: activation time courses, transitions, goal events
    and when the goal was reached."""

    task: str
    u: np.ndarray  # steps x N
    m: np.ndarray
    transitions: list[Transition]
    events: list[GoalStatus]
    reached_step: int | None
    labels: list[str]
    world: ScriptedWorld
    core: OrganizationCore = field(repr=False)

    def onsets(self) -> list[str]:
        """Labels of motor neurons in the order they first switched on."""
        seen: list[str] = []
        for t in self.transitions:
            if t.on and t.label not in seen:
                seen.append(t.label)
        return seen

    def onset(self, label: str) -> int | None:
        return next((t.step for t in self.transitions if t.on and t.label == label), None)

    def on_periods(self, label: str) -> int:
        return sum(1 for t in self.transitions if t.on and t.label == label)


def drive(
    core: OrganizationCore,
    world: ScriptedWorld,
    steps: int,
    *,
    stop_when_reached: int | None = None,
    until: int | None = None,
) -> tuple[list, list, list[Transition], list[GoalStatus], int | None]:
    """Run core and world in lock-step; returns u/m rows, transitions, events and the reached step."""
    us, ms, transitions, events = [], [], [], []
    was_on: set[int] = set()
    reached = None
    for _ in range(steps):
        res = core.step(
            gripper=world.gripper_state(),
            detections=world.detections(),
            motion=world.motion_state(),
        )
        us.append(res.u)
        ms.append(res.m)
        events.extend(res.events)
        now_on = {i for i, _, _ in res.active}
        for i in sorted(now_on ^ was_on):
            transitions.append(Transition(res.step, i, core.labels[i], i in now_on))
        was_on = now_on
        if reached is None and any(e.state == "reached" for e in res.events):
            reached = res.step
        world.advance([lbl for _, lbl, _ in res.active], res.target_color, res.ground_color)
        if (
            reached is not None
            and stop_when_reached is not None
            and res.step >= reached + stop_when_reached
        ):
            break
    return us, ms, transitions, events, reached


def run_task(
    name: str,
    steps: int = 900,
    *,
    core: OrganizationCore | None = None,
    stall: frozenset[str] = frozenset(),
    settle: int = 60,
    **world_overrides,
) -> Run:
    task = TASKS[name]
    if core is None:
        from nad.services.organization.core import OrganizationCore

        core = OrganizationCore.from_file()
    world = ScriptedWorld(**{**task.world, **world_overrides}, stall=stall)
    reply = core.request(GoalRequest(action="set", goal=task.goal, params=task.params))
    if not reply.accepted:
        raise ValueError(reply.message)
    us, ms, transitions, events, reached = drive(core, world, steps, stop_when_reached=settle)
    return Run(
        name, np.array(us), np.array(ms), transitions, events, reached, core.labels, world, core
    )


def format_run(run: Run) -> str:
    task = TASKS[run.task]
    lines = [
        f"task {run.task}: {task.description}",
        f"goal {task.goal}({', '.join(f'{k}={v}' for k, v in task.params.items())})",
        "step  no.  motor neuron                  state",
    ]
    lines += [
        f"{t.step:5d} {t.index:4d}  {t.label:28s}  {'on' if t.on else 'off'}"
        for t in run.transitions
    ]
    if run.reached_step is None:
        lines.append(f"goal NOT reached within {len(run.u)} steps")
    else:
        lines.append(f"goal reached at step {run.reached_step}")
    return "\n".join(lines)
