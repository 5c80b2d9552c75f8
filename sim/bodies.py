"""Reads of a pymunk body by Chipmunk's own getters, which pymunk's properties call: a pose
is read several times a tick per body, and the property's Vec2d costs more than the read."""

from __future__ import annotations

import pymunk
from pymunk._chipmunk import lib


def body_pose(body: pymunk.Body) -> tuple[float, float, float]:
    """``body``'s x, y (m) and angle (rad), as ``body.position`` and ``body.angle`` give them."""
    cp_body = body._body
    p = lib.cpBodyGetPosition(cp_body)
    return p.x, p.y, lib.cpBodyGetAngle(cp_body)
