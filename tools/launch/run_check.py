"""``nad run``'s check of its inputs (the world and the network built once, each robot's goal
tried), in a child interpreter while the router and the services come up.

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


class CheckApart:
    """:func:`nad.tools.launch.run_plan.check_inputs` in a child interpreter, started at once;
    :meth:`result` waits for what it refused (None: nothing)."""

    def __init__(self, args, robots: list[RobotRun]):
        job = {"scenario": args.scenario, "realism": args.realism,
               "network": str(args.network) if args.network else None,
               "robots": [{"name": r.name, "goal": r.goal, "params": r.params, "process": r.process}
                          for r in robots]}
        self.proc = subprocess.Popen([sys.executable, "-m", "nad.tools.launch.run_check"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert self.proc.stdin is not None
        self.proc.stdin.write(json.dumps(job))  # a few hundred bytes: the pipe holds them
        self.proc.stdin.close()
        self.proc.stdin = None  # communicate() then only reads

    def result(self) -> str | None:
        out, err = self.proc.communicate()
        if self.proc.returncode == 0:
            return None
        return out.strip() or f"checking the inputs failed:\n{err[-2000:]}"


def check_apart(args, robots: list[RobotRun]) -> str | None:
    """What :func:`nad.tools.launch.run_plan.check_inputs` refuses, or None, from a child interpreter."""
    return CheckApart(args, robots).result()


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
