"""``nad run``'s check of its inputs (the world and the network built once, each robot's goal
tried), in a child interpreter while the router comes up.

Building the world imports OpenCV and pymunk; done in ``nad run`` itself, the supervisor would
hold them (16-18 MB resident) for the whole run without using them again.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

from nad.tools.launch.run_robots import RobotRun


def check_apart(args, robots: list[RobotRun]) -> str | None:
    """What :func:`nad.tools.launch.run_plan.check_inputs` refuses, or None, from a child interpreter."""
    job = {"scenario": args.scenario, "realism": args.realism,
           "network": str(args.network) if args.network else None,
           "robots": [{"name": r.name, "goal": r.goal, "params": r.params, "process": r.process} for r in robots]}
    done = subprocess.run([sys.executable, "-m", "nad.tools.launch.run_check"], input=json.dumps(job),
                          capture_output=True, text=True)
    if done.returncode == 0:
        return None
    return done.stdout.strip() or f"checking the inputs failed:\n{done.stderr[-2000:]}"


def main() -> int:
    from nad.tools.launch.run_plan import check_inputs

    job = json.loads(sys.stdin.read())
    args = SimpleNamespace(scenario=job["scenario"], realism=job["realism"],
                           network=Path(job["network"]) if job["network"] else None)
    problem = check_inputs(args, [SimpleNamespace(**r) for r in job["robots"]])  # type: ignore[misc]
    if problem:
        print(problem)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
