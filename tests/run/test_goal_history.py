"""The run's goal history: replacements, cancels, failures and organization restarts."""

from __future__ import annotations

from nad.bus_schemas import GoalStatus
from nad.tools.launch.run_goals import GoalHistory, run_over
from tests.helpers.messages import goal_status

PUSH = {"object": "blue", "ground": "lightyellow"}


def status(goal: str, state: str, step: int, params=None, reason: str = "") -> GoalStatus:
    params = PUSH if params is None else params
    return goal_status(state, step, goal, params, stamp=step * 45_000_000, reason=reason)


def feed(h: GoalHistory, *msgs: GoalStatus) -> GoalHistory:
    for m in msgs:
        h.on_status(m)
    return h


# deliver replaced by push at step 161
REPLACED = (
    status("deliver", "active", 0),
    status("deliver", "cancelled", 161),
    status("push", "active", 161),
)


def test_a_replacement_ends_the_old_goal_replaced_and_counts_once():
    h = feed(GoalHistory(), *REPLACED, status("push", "reached", 328))
    assert [(r.goal, r.end, r.end_step) for r in h.records] == [
        ("deliver", "replaced", 161),
        ("push", "reached", 328),
    ]
    assert h.changes == 2 and h.cancelled_step is None
    assert run_over(h, 337, 2, 10) is None and run_over(h, 338, 2, 10) == "reached"
    assert run_over(h, 338, 3, 10) is None  # a scripted change still to come


def test_a_cancel_alone_is_known_two_steps_later_and_ends_the_run():
    h = feed(GoalHistory(), status("deliver", "active", 0), status("deliver", "cancelled", 50))
    assert run_over(h, 51, 2, 10) is None
    h.on_step(52)
    assert h.cancelled_step == 50 and run_over(h, 52, 2, 10) == "cancelled"
    assert h.records[0].end == "cancelled"


def test_a_failure_keeps_its_reason_and_a_cancel_after_reached_is_noted():
    h = feed(
        GoalHistory(),
        status("push", "active", 0),
        status("push", "regenerated", 90),
        status("push", "failed", 200, reason="approachTarget made no progress"),
    )
    assert h.records[0].end == "failed" and h.records[0].regenerations == 1
    assert "FAILED at step 200" in h.lines()[1] and "regenerated 1x" in h.lines()[1]
    h = feed(
        GoalHistory(),
        status("push", "active", 0),
        status("push", "reached", 80),
        status("push", "cancelled", 90, reason="after it was reached"),
    )
    h.on_step(92)
    assert h.records[0].end == "reached" and h.records[0].withdrawn_step == 90
    assert run_over(h, 92, 2, 10) == "cancelled"


def test_a_restarted_organizations_start_up_goal_events_are_not_goal_changes():
    h = feed(GoalHistory(), *REPLACED)
    h.organization_restarted()
    # its own --goal at start, then the run's request for the current goal
    feed(
        h, status("deliver", "active", 0), status("push", "active", 0)
    )  # before the reply: absorbed
    h.resumed()
    feed(
        h,
        status("deliver", "cancelled", 1),
        status("push", "active", 1),
        status("push", "reached", 120),
    )
    assert [(r.goal, r.end) for r in h.records] == [("deliver", "replaced"), ("push", "reached")]
    assert h.changes == 2 and h.records[1].restarts == 1
    assert run_over(h, 130, 2, 10) == "reached"
