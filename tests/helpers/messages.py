"""Bus messages that many tests make, with the fields they usually leave alone."""

from __future__ import annotations

from nad.bus_schemas import GoalStatus, Header

__all__ = ["goal_status"]


def goal_status(
    state: str,
    step: int,
    goal: str = "deliver",
    params: dict[str, str] | None = None,
    *,
    stamp: int = 0,
    seq: int = 0,
    reason: str = "",
) -> GoalStatus:
    """The organization's status of ``goal`` (no params unless given) at ``step``."""
    return GoalStatus(
        header=Header(stamp=stamp, seq=seq, source="organization"),
        goal=goal,
        params={} if params is None else params,
        state=state,
        step=step,
        reason=reason,
    )
