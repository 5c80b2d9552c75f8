"""Stand-ins for an evaluation run, for the pool's tests: module-level, so workers import them."""

from __future__ import annotations

import os
from pathlib import Path

from nad.tools.evaluation.runner import RunResult


def run_or_die(job) -> RunResult:
    """A run that ends at once as a success, except that a scenario whose name holds ``dies``
    kills its worker process every time, and one that holds ``dies-once`` the first time only
    (it leaves a file beside the scenario's name to know)."""
    name = Path(job.scenario)
    if "dies-once" in name.name:
        seen = name.with_name(name.name + ".died")
        if not seen.exists():
            seen.touch()
            os._exit(3)
    elif "dies" in name.name:
        os._exit(3)
    return RunResult(
        job.scenario, job.goal, job.params, "success", "", "reached", True, 1.0, 1.0, 0.0
    )
