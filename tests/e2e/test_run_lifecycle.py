"""``nad run`` cleans up whatever ends it: no stray services, and a finished recording."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pytest

from nad.services.recorder.reader import info
from tests.helpers.waits import poll_until


def _processes_with(marker: str) -> list[int]:
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if marker in proc.joinpath("cmdline").read_bytes().decode(errors="replace"):
                    pids.append(int(proc.name))
            except OSError:
                continue
    return pids


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux-only")
def test_sigkill_of_nad_run_takes_every_service_down_cleanly(procs, tmp_path):
    robot = f"kill{int(time.time() * 1000) % 10**9}"  # marks this run's processes
    out = tmp_path / "run"
    p = procs.nad(
        "run",
        "run",
        "--robot",
        robot,
        "--rate",
        "1",
        "--out",
        str(out),
        "--no-plots",
    )
    recording = out / "run.mcap"
    poll_until(lambda: recording.exists() and recording.stat().st_size >= 50_000, 60, 0.2)
    assert len(_processes_with(robot)) >= 6  # nad run itself and its services
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=10)
    poll_until(lambda: not _processes_with(robot), 20, 0.2)
    assert _processes_with(robot) == []
    summary = info(recording)
    assert not any(f.truncated for f in summary.files)  # the recorder finished the file
    assert summary.messages > 100
