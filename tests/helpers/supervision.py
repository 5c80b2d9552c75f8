"""A `nad run` whose processes a test kills: find them by command line, wait for their restart."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from nad.services.runtime import Node
from tests.helpers.probe import probe
from tests.helpers.procs import ProcessGroup, free_port, wait_listening
from tests.helpers.waits import poll_until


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
    poll_until(lambda: [p for p in service_pids(marker, module) if p != old], timeout_s, 0.05)


@dataclass(frozen=True)
class Supervised:
    """A finished supervised run: its return code, stdout, stderr and ``--out`` folder."""

    returncode: int
    stdout: str
    stderr: str
    out: Path


def supervised_run(
    folder: Path,
    started: list,
    robot: str,
    extra: tuple[str, ...],
    kill: Callable[[Node, int], None],
) -> Supervised:
    """``nad run --robot ROBOT EXTRA`` with ``kill(probe, port)`` done on it mid-run, to its end.
    Every process it starts ends, also on failure."""
    group = ProcessGroup(folder)
    port = free_port()
    out = folder / "run"
    try:
        run = group.python(
            "run",
            "-m",
            "nad.tools.nad",
            "run",
            "--robot",
            robot,
            "--port",
            str(port),
            "--out",
            str(out),
            "--no-plots",
            "--timeout",
            "120",
            *extra,
        )
        started.append(run)
        wait_listening(port, 30)
        with probe(port, robot=robot) as node:
            kill(node, port)
        rc = run.wait(timeout=180)
        return Supervised(rc, group.output("run"), group.errors("run"), out)
    finally:
        group.stop_all()
