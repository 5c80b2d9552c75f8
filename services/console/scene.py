"""A simulator scenario -> the arena the page draws (walls, ground patches, obstacles, movers), and the
colour of every named colour, so the page paints what the simulator renders."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from nad.sim.colors import BGR
from nad.sim.scenario import load_scenario


def css(bgr: tuple[int, int, int]) -> str:
    b, g, r = bgr
    return f"#{r:02x}{g:02x}{b:02x}"


PALETTE: dict[str, str] = {name: css(c) for name, c in BGR.items()}


def describe_scenario(path_or_name: str | Path) -> dict[str, Any]:
    """A bad name or file raises ValueError / FileNotFoundError with the simulator's message."""
    s = load_scenario(path_or_name)
    return {
        "name": s.name,
        "width": s.arena.width,
        "depth": s.arena.depth,
        "patches": [
            {"name": p.name, "color": p.color, "polygon": [list(v) for v in p.polygon]}
            for p in s.patches
        ],
        "obstacles": [
            {
                "name": o.name,
                "shape": o.shape,
                "x": o.x,
                "y": o.y,
                "theta": o.theta,
                "length": o.length,
                "width": o.width,
                "radius": o.radius,
            }
            for o in s.obstacles
        ],
        # scripted bodies: their shapes here, where they are from sim/truth (by name)
        "movers": [
            {
                "name": m.name,
                "shape": m.shape,
                "theta": m.theta,
                "length": m.length,
                "width": m.width,
                "radius": m.radius,
            }
            for m in s.movers
        ],
    }
