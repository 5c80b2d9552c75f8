"""Pictures of a ``nad run``: the neurons' time courses (like Figs. 6-13 of the paper)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nad.services.organization.plots import run_figures
from nad.tools.commands.recording_plots import figure_prefix, task_label


def write_run_pictures(out: Path, watch, scenario: str, robot: str | None = None) -> list[Path]:
    """The figures of one robot's organization (``robot``: of several, named in the files)."""
    if not watch.states:
        return []
    u = np.array([s.u for s in watch.states])
    m = np.array([s.m for s in watch.states])
    prefix = figure_prefix(scenario) + ("" if robot is None else f"-{robot}")
    label = task_label(scenario) + ("" if robot is None else f", robot {robot}")
    return run_figures(u, m, label, out, prefix)
