"""Bus messages that many tests make, with the fields they usually leave alone."""

from __future__ import annotations

from nad.bus_schemas import Detection, GoalStatus, Header

__all__ = ["goal_status", "seen_brick", "seen_ground", "seen_target"]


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


def seen_target(color: str, **fields) -> Detection:
    """A visible brick of ``color`` that is the organization's target."""
    return Detection(color=color, kind="object", visible=True, role="target", **fields)


def seen_brick(color: str, **fields) -> Detection:
    """A visible brick of ``color`` that is not the target."""
    return Detection(color=color, kind="object", visible=True, role="none", **fields)


def seen_ground(color: str, **fields) -> Detection:
    """A visible patch of ``color`` that is the organization's ground."""
    return Detection(color=color, kind="ground", visible=True, role="ground", **fields)
