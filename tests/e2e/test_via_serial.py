"""Task 1A with the bridge driving the simulated robot through its emulated serial line (a pty)."""

from __future__ import annotations

import json

from nad.services.recorder.reader import open_recording
from tests.helpers.runs import TASK_1A, nad_command

VIA_SERIAL = nad_command(
    "run",
    *TASK_1A,
    "--via-serial",
    "--rate",
    "1.5",
    "--out",
    "{out}",
    "--timeout",
    "90",
    "--no-plots",
    timeout_s=300,
)


def queue_ahead(runs, items) -> None:
    """The run queued at the session's start (tests/conftest.py): it is judged by itself."""
    if items:
        runs.job(("via serial",), VIA_SERIAL)


def test_task_1a_through_the_serial_line(lockstep_run):
    r, tmp_path = lockstep_run.result(("via serial",), VIA_SERIAL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "goal deliver reached" in r.stdout
    assert "deliver: yes, green inside lightblue" in r.stdout
    keys = {}
    for m in open_recording(tmp_path / "run.mcap"):
        keys.setdefault(m.key, []).append(m)
    # The sensors came from the bridge (over the serial line), not from the simulator.
    sources = {
        json.loads(m.payload)["header"]["source"] for m in keys["nad/khepera/sensors/proximity"]
    }
    assert sources == {"bridge"}
    statuses = [json.loads(m.payload)["state"] for m in keys.get("nad/khepera/bridge/status", [])]
    assert "ok" in statuses
    # One time base in the recording: the bridge stamps with the simulation clock.
    last_clock = max(m.log_time for m in keys["nad/clock"])
    assert (
        max(m.log_time for m in keys["nad/khepera/sensors/proximity"]) <= last_clock + 1_000_000_000
    )
