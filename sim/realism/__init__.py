"""Realism profiles for the simulator: camera, lighting, IR, wheels and link effects as data.

    from nad.sim.realism import load_realism
    realism = load_realism("webcam")        # a shipped profile (sim/realism/profiles/) or a path
    drawn = realism.draw(seed)              # one value per range: what one run uses
    World(scenario, realism=realism)        # the world draws it from the scenario's seed

See sim/README.md ("Realism") for every field and where its figures come from. Names are
imported on first use, so reading scenario files does not load numpy or OpenCV.
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "CameraEffects": "camera_effects",
    "DROPPED": "camera_effects",
    "FRESH": "camera_effects",
    "LATE": "camera_effects",
    "Lighting": "lighting",
    "Link": "link",
    **dict.fromkeys(
        (
            "IDEAL",
            "SECTIONS",
            "CameraRealism",
            "IRRealism",
            "LightingRealism",
            "LinkRealism",
            "Realism",
            "RealismError",
            "WheelsRealism",
            "available_profiles",
            "load_realism",
            "parse_realism",
            "stream",
        ),
        "spec",
    ),
}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
