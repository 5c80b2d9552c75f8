"""A `nad run` whose processes a test kills: find them by command line, follow the run's step."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from nad.services.runtime import BusSettings, Node
from tests.helpers.procs import free_port, wait_listening


def service_pids(marker: str, module: str) -> list[int]:
    """The pids of the processes running ``module`` whose command line holds ``marker``."""
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                argv = proc.joinpath("cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if any(marker.encode() in a for a in argv) and module.encode() in argv:
                pids.append(int(proc.name))
    return pids


def wait_new_pid(marker: str, module: str, old: int, timeout_s: float = 60.0) -> None:
    """Until the restarted process runs (a pid other than the killed one)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not [p for p in service_pids(marker, module) if p != old]:
        time.sleep(0.05)


def start_run(procs, robot: str, out: Path, *extra: str) -> tuple[object, int]:
    """``nad run`` (task 1a, no pictures, 120 s simulated at most) for ``robot`` on a free port,
    its router listening; (the process, the port)."""
    port = free_port()
    run = procs.python("run", "-m", "nad.tools.nad", "run", *extra, "--robot", robot, "--port", str(port),
                       "--out", str(out), "--no-plots", "--timeout", "120")
    wait_listening(port, 30)
    return run, port


@contextmanager
def step_probe(robot: str, port: int) -> Iterator[Callable[[int], int]]:
    """A probe on the run's bus that follows the organization's step; yields ``until(step)``,
    which waits (60 s at most) for that step and returns the step reached."""
    step = [0]
    with Node("probe", robot=robot, settings=BusSettings(connect=(f"tcp/127.0.0.1:{port}",)), alive=False,
              bus_log=False) as node:
        node.subscribe("org/behaviors", lambda m, _k: step.__setitem__(0, m.step))

        def until(at: int) -> int:
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and step[0] < at:
                node.poll(0.02)
            return step[0]

        yield until


def finished(procs, run) -> tuple[str, str]:
    """The run's exit (0, else its output in the failure) and its (stdout, stderr)."""
    assert run.wait(timeout=180) == 0, procs.output("run")[-3000:] + procs.errors("run")[-2000:]
    return procs.output("run"), procs.errors("run")
