"""The goal history of a run, from ``org/goal/status``: every goal set, when, and how it ended.

Pure: ``nad run`` feeds it the statuses and the steps it sees and asks whether the run is over.
A replacement shows as ``cancelled`` + ``active`` in the same step; a cancel alone is a
``cancelled`` with no ``active`` after it, known once a later step has been seen.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from nad.bus_schemas import GoalStatus


@dataclass
class GoalRecord:
    """One goal of a run: when it was set, how and when it ended, and how often it regenerated."""

    goal: str
    params: dict[str, str]
    set_step: int
    set_time: float = 0.0  # sim time, s (from the status's stamp: right across restarts)
    end: str = "active"  # active | reached | failed | cancelled | replaced
    end_step: int | None = None
    end_time: float | None = None
    reason: str = ""
    regenerations: int = 0
    withdrawn_step: int | None = None  # cancelled after it was reached
    restarts: int = 0  # times the organization was restarted (and given this goal again)

    @property
    def text(self) -> str:
        args = ", ".join(f"{k}={v}" for k, v in sorted(self.params.items()))
        return f"{self.goal}({args})"


@dataclass
class GoalHistory:
    """The goals of a run as the organization's status events tell them, across cancels,
    replacements and restarts."""

    records: list[GoalRecord] = field(default_factory=list)
    changes: int = 0  # goals set plus cancels on their own: one per request that took effect
    cancelled_step: int | None = None  # the run ended in a cancel (not a replacement)
    cancelled_time: float | None = None
    _pending_cancel: tuple[int, GoalRecord | None, float] | None = None
    # After an organization restart: the goal it is given again, and whether the run's request
    # for it has been accepted; its start-up goal events are not changes of the run's goal.
    _resume: GoalRecord | None = None
    _resume_sent: bool = False

    @property
    def current(self) -> GoalRecord | None:
        return self.records[-1] if self.records else None

    def organization_restarted(self) -> None:
        rec = self.current
        if rec is not None and self.cancelled_step is None:
            rec.restarts += 1
            self._resume, self._resume_sent = rec, False
            self._pending_cancel = None

    def resumed(self) -> None:
        """The restarted organization accepted the current goal again."""
        self._resume_sent = True

    def on_status(self, msg: GoalStatus) -> None:
        if self._resume is not None and msg.state in ("active", "cancelled"):
            r = self._resume
            if (
                self._resume_sent
                and msg.state == "active"
                and msg.goal == r.goal
                and dict(msg.params) == r.params
            ):
                self._resume = None
            return
        if self._pending_cancel is not None and not (
            msg.state == "active" and msg.step == self._pending_cancel[0]
        ):
            self._confirm_cancel(self._pending_cancel)
        rec = self.current
        if msg.state == "active":
            if self._pending_cancel is not None:  # cancelled + active in one step: a replacement
                _, old, _ = self._pending_cancel
                if old is not None and old.end == "cancelled":
                    old.end = "replaced"
                self._pending_cancel = None
            elif rec is not None and rec.end == "active":  # defensive: never left open
                rec.end, rec.end_step, rec.end_time = "replaced", msg.step, _time(msg)
            self.changes += 1
            self.cancelled_step = None
            self.records.append(GoalRecord(msg.goal, dict(msg.params), msg.step, _time(msg)))
        elif msg.state == "cancelled":
            target = rec if rec is not None and msg.goal and rec.goal == msg.goal else None
            if target is not None:
                if target.end == "reached":
                    target.withdrawn_step = msg.step
                elif target.end == "active":
                    target.end, target.end_step, target.end_time = "cancelled", msg.step, _time(msg)
            self._pending_cancel = (msg.step, target, _time(msg))
        elif rec is not None and msg.state == "reached" and rec.end == "active":
            rec.end, rec.end_step, rec.end_time = "reached", msg.step, _time(msg)
        elif rec is not None and msg.state == "failed" and rec.end == "active":
            rec.end, rec.end_step, rec.end_time, rec.reason = (
                "failed",
                msg.step,
                _time(msg),
                msg.reason,
            )
        elif rec is not None and msg.state == "regenerated":
            rec.regenerations += 1

    def on_step(self, step: int) -> None:
        """The organization's step as seen on org/behaviors: a cancel two steps back stands alone."""
        if self._pending_cancel is not None and step >= self._pending_cancel[0] + 2:
            self._confirm_cancel(self._pending_cancel)

    def _confirm_cancel(self, pending: tuple[int, GoalRecord | None, float]) -> None:
        step, _, t = pending
        self._pending_cancel = None
        self.changes += 1
        self.cancelled_step, self.cancelled_time = step, t

    def lines(self) -> list[str]:
        rows = [f"{'step':>6} {'time/s':>8}  {'goal':<44} ended"]
        for r in self.records:
            rows.append(f"{r.set_step:6d} {r.set_time:8.2f}  {r.text:<44} {_ending(r)}")
        if self.cancelled_step is not None:
            rows.append(
                f"{self.cancelled_step:6d} {self.cancelled_time:8.2f}  {'cancel':<44} "
                "the run ended with no goal"
            )
        return rows


def _time(msg: GoalStatus) -> float:
    return msg.header.stamp / 1e9


def _ending(r: GoalRecord) -> str:
    at = "" if r.end_step is None else f" at step {r.end_step} ({r.end_time:.2f} s)"
    text = {
        "active": "still active at the end (not reached)",
        "reached": f"reached{at}",
        "failed": f"FAILED{at}: {r.reason}",
        "cancelled": f"cancelled{at}",
        "replaced": f"replaced{at} before it was reached",
    }[r.end]
    if r.regenerations:
        text += f", regenerated {r.regenerations}x"
    if r.restarts:
        text += f", organization restarted {r.restarts}x (steps count again from 0)"
    if r.withdrawn_step is not None:
        text += f", cancelled at step {r.withdrawn_step}"
    return text


def run_over(h: GoalHistory, last_step: int, expected_changes: int, settle: int) -> str | None:
    """Why the run is over ('reached', 'failed', 'cancelled'), or None: every scripted change
    has taken effect and the last goal has settled for ``settle`` steps (a cancel: at once)."""
    if h.changes < expected_changes or h._pending_cancel is not None:
        return None
    if h.cancelled_step is not None:
        return "cancelled"
    rec = h.current
    if (
        rec is not None
        and rec.end in ("reached", "failed")
        and rec.end_step is not None
        and last_step >= rec.end_step + settle
    ):
        return rec.end
    return None
