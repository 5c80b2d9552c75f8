"""Each console channel's JSON as a pure function of the bus message it shows (``ConsoleCore``
calls them; a channel with no message yet is left out of the frame)."""

from __future__ import annotations

from typing import Any

from nad.bus_schemas import NeuralFields, OrgState, SceneMemoryState
from nad.services.console.states import classify_all


def rounded(x: float, nd: int = 4) -> float:
    """A float as the page gets it: ``nd`` decimals (the frames stay small)."""
    return round(float(x), nd)


def pose_json(p: Any) -> dict[str, float]:
    """A pose (anything with x, y, theta: a Pose2D, Odometry, the scene memory's robot) as the
    page draws it."""
    return {"x": rounded(p.x), "y": rounded(p.y), "theta": rounded(p.theta)}


def state_json(s: OrgState, recv: float) -> dict[str, Any]:
    """org/state: the neurons' activations and their states, and when it was received."""
    return {
        "step": s.step,
        "stamp": s.header.stamp,
        "recv": recv,
        "states": classify_all(s.u, s.m),
        "u": [rounded(x, 3) for x in s.u],
        "m": [rounded(x, 3) for x in s.m],
    }


def fields_json(f: NeuralFields) -> dict[str, Any]:
    """vision/fields: each brick colour's selection field over the image's angles."""
    return {
        "stamp": f.image_stamp,
        "first_angle": rounded(f.first_angle),
        "step": rounded(f.step, 6),
        "threshold": f.threshold,
        "fields": [
            {
                "color": x.color,
                "activation": x.activation,
                "input": x.input,
                "peak": x.peak,
                "held": x.held,
            }
            for x in f.fields
        ],
    }


def memory_json(m: SceneMemoryState) -> dict[str, Any]:
    """motion/memory: the scene memory's grid, its sightings and the search's pull."""
    return {
        "cell": m.cell,
        "origin_x": rounded(m.origin_x),
        "origin_y": rounded(m.origin_y),
        "cols": m.cols,
        "rows": m.rows,
        "looked": list(m.looked),
        "sightings": [
            {"color": s.color, "x": rounded(s.x), "y": rounded(s.y), "level": rounded(s.level, 2)}
            for s in m.sightings
        ],
        "robot": pose_json(m),
        "searching": m.searching,
        "attracting": m.attracting,
        "attraction": rounded(m.attraction),
        "pull": rounded(m.pull, 3),
    }
