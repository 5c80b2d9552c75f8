"""A `nad run` whose processes a test kills: find them by command line, wait for their restart."""

from __future__ import annotations

import time
from pathlib import Path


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
