"""A flood of 1 MB payloads on ``sensors/proximity`` during task 1A: every process stays within
its byte budget, the goal is reached at (within 10 % of) its undisturbed step, and the recording
says how much of the attacker's bytes it skipped.

The measure is the lockstep step count (wall time on a shared host is noise). The flood is 2 x
FLOOD 1 MB payloads (random bytes, then valid-looking JSON with a real header), fewer than an
attacker's 2,000 to keep CI short, but several times every budget it must stay under (an inbox's
and the recorder's queue: 32 MiB; the recorder's evidence: 8 MiB), so an unbounded queue would
show (the issue's 2 x 1,000 passes too: FLOOD = 1000, 2.7 s of flood, same step, no service
grown by more than 45 MB). Each service's log gives its inbox's peak (``inbox peak``), /proc
its resident peak (VmHWM, against the undisturbed run's).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import threading
import time
from pathlib import Path

import zenoh

from nad.bus_schemas.registry import topic, topic_for_key
from nad.services.recorder.budget import EVIDENCE_BYTES, QUEUE_BYTES
from nad.services.recorder.reader import info
from nad.services.runtime import Node
from nad.services.runtime.config import BusSettings
from nad.services.runtime.drops import dropped_counts
from nad.services.runtime.inbox import INBOX_BYTES
from nad.services.runtime.log import logged_fields
from nad.services.runtime.node import INBOX_PEAK
from tests.helpers.procs import NAD, REPO, free_port

COMPARED_RUNS = True  # a flooded run's step compared with an undisturbed run's: after every other module, alone (tests/conftest.py)
FLOOD = 150  # payloads of each kind: 300 MB, 9 times an inbox's budget
MB = 1_000_000
BUDGET = 64 * 2**20  # the acceptance's bound on what one process may queue or grow by
SERVICES = ("sim", "motion", "organization", "vision", "recorder")
PROX = topic("sensors/proximity")


def _nad_run(out: Path, port: int) -> subprocess.Popen:
    return subprocess.Popen(
        [
            *NAD,
            "run",
            "--scenario",
            "task1a",
            "--out",
            str(out),
            "--port",
            str(port),
            "--timeout",
            "120",
            "--wall-timeout",
            "240",
            "--no-plots",
            "--log-level",
            "info",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )


class _PeakRss:
    """The resident peak (VmHWM) of every process below ``root``, by service, sampled until stopped."""

    def __init__(self, root: int):
        self.root, self.peak_kb = root, {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _children(self) -> dict[int, int]:
        parents = {}
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                try:
                    stat = Path(f"/proc/{entry}/stat").read_text()
                except OSError:
                    continue
                parents[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])
        below, grew = {self.root}, True
        while grew:
            more = {p for p, pp in parents.items() if pp in below} - below
            below |= more
            grew = bool(more)
        return {p: parents[p] for p in below - {self.root} if p in parents}

    def _run(self) -> None:
        deadline = time.monotonic() + 300
        while not self._stop.is_set() and time.monotonic() < deadline:
            for pid in self._children():
                try:
                    cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                    status = Path(f"/proc/{pid}/status").read_text()
                except OSError:
                    continue
                name = next(
                    (c.decode().rsplit(".", 1)[-1] for c in cmd if c.startswith(b"nad.services.")),
                    None,
                )
                hwm = re.search(r"VmHWM:\s+(\d+)", status)
                if name and hwm:
                    self.peak_kb[name] = max(self.peak_kb.get(name, 0), int(hwm.group(1)))
            self._stop.wait(0.1)

    def stop(self) -> dict[str, int]:
        self._stop.set()
        self._thread.join(timeout=5)
        return self.peak_kb


def _finish(p: subprocess.Popen, timeout_s: float = 240) -> tuple[str, str]:
    try:
        return p.communicate(timeout=timeout_s)
    finally:
        if p.poll() is None:  # stopped also on failure: nad run ends its own children
            p.terminate()
            p.communicate(timeout=30)


def _reached_step(stdout: str) -> int:
    m = re.search(r"^goal deliver reached at step (\d+)", stdout, re.M)
    assert m, stdout[-3000:]
    return int(m.group(1))


def _log(out: Path, name: str) -> str:
    return (out / "logs" / f"{name}.log").read_text(errors="replace")


def _inbox_peak(out: Path, name: str) -> int:
    peaks = [
        logged_fields(ln, INBOX_PEAK) for ln in _log(out, name).splitlines() if INBOX_PEAK in ln
    ]
    assert peaks, f"{name} logged no {INBOX_PEAK!r}"
    return max(int(p["bytes"]) for p in peaks)


def _payloads() -> list[bytes]:
    """FLOOD random ones, then FLOOD valid-looking ones; 8 distinct of each kind (the test's own
    memory stays small however big the flood)."""
    random_bytes = [os.urandom(MB) for _ in range(8)]
    valid_looking = []
    for i in range(8):
        head = json.dumps({"header": {"stamp": 10**9, "seq": i, "source": "sim"}, "values": []})[
            :-2
        ]
        body = ",".join(["1023"] * ((MB - len(head)) // 5))
        valid_looking.append((head + body + "]}").encode())
    return [random_bytes[i % 8] for i in range(FLOOD)] + [
        valid_looking[i % 8] for i in range(FLOOD)
    ]


def _flood(port: int, payloads: list[bytes], sent: list[float], done: threading.Event) -> None:
    """Wait until those who take proximity are up, send everything (``sent`` gets the seconds it
    took), stay connected until ``done`` (a closing session may discard what it still holds)."""
    settings = BusSettings.for_mode(
        "client", connect=[f"tcp/127.0.0.1:{port}"], connect_timeout_s=60
    )
    with Node("attacker", settings=settings, alive=False, bus_log=False) as node:
        assert not node.wait_for({"motion", "organization", "recorder"}, timeout_s=60), (
            "never came up"
        )
        pub = node.session.declare_publisher(
            PROX.key(), congestion_control=zenoh.CongestionControl.BLOCK
        )
        t0 = time.monotonic()
        for payload in payloads:  # an attacker that waits for the bus rather than lose a byte
            pub.put(payload)
        sent.append(time.monotonic() - t0)
        done.wait(240)
        pub.undeclare()


def test_a_flood_of_1mb_payloads_stays_within_every_budget_and_task_1a_is_on_time(
    tmp_path, nothing_beside
):
    quiet_out, flood_out = tmp_path / "quiet", tmp_path / "flood"
    run = _nad_run(quiet_out, free_port())
    quiet_rss = _PeakRss(run.pid)
    stdout, stderr = _finish(run)
    quiet_kb = quiet_rss.stop()
    assert run.returncode == 0, stdout[-3000:] + stderr[-3000:]
    quiet_step = _reached_step(stdout)

    payloads = _payloads()
    port = free_port()
    run = _nad_run(flood_out, port)
    flood_rss = _PeakRss(run.pid)
    sent: list[float] = []
    done = threading.Event()
    attacker = threading.Thread(target=_flood, args=(port, payloads, sent, done), daemon=True)
    attacker.start()
    try:
        stdout, stderr = _finish(run)
    finally:
        done.set()
    flood_kb = flood_rss.stop()
    attacker.join(timeout=60)
    print(
        f"\nflood of {len(payloads)} x 1 MB sent in {sent[0] if sent else float('nan'):.1f} s; "
        f"reached at step {quiet_step} undisturbed, {_reached_step(stdout)} flooded; resident peak "
        "(MB, quiet -> flood): "
        + ", ".join(
            f"{n} {quiet_kb.get(n, 0) / 1e3:.0f} -> {flood_kb.get(n, 0) / 1e3:.0f}"
            for n in SERVICES
        )
    )
    assert run.returncode == 0, stdout[-3000:] + stderr[-3000:]
    assert sent and not attacker.is_alive(), "the flood never got through"

    # on time: lockstep's steps, the fair measure
    assert abs(_reached_step(stdout) - quiet_step) <= 0.1 * quiet_step

    # the flood arrived and was dropped before decoding, counted and summed up on close
    for name in ("motion", "organization"):
        counts = dropped_counts(_log(flood_out, name))
        assert counts["oversize"] > 0 and counts["malformed"] == 0, (name, counts)
    assert "oversize" in stdout  # the run's dropped-input table

    _check_memory(flood_out, quiet_kb, flood_kb)
    _check_recording(flood_out, quiet_out, len(payloads), stdout)


def _check_memory(flood_out: Path, quiet_kb: dict, flood_kb: dict) -> None:
    # no process queued more than its budget, nor grew by more than the acceptance's bound
    for name in SERVICES:
        assert _inbox_peak(flood_out, name) <= INBOX_BYTES <= BUDGET, name
        grown = (flood_kb[name] - quiet_kb[name]) * 1024
        assert grown <= BUDGET, f"{name} grew by {grown / 1e6:.0f} MB"
    queue = [
        logged_fields(ln, "queue peak")
        for ln in _log(flood_out, "recorder").splitlines()
        if "queue peak" in ln
    ]
    assert queue and int(queue[-1]["bytes"]) <= QUEUE_BYTES


def _check_recording(flood_out: Path, quiet_out: Path, sent: int, stdout: str) -> None:
    # the recording kept evidence up to its budget and says how much it skipped
    loss = info(flood_out / "run.mcap").loss
    evidence = loss.oversize.get(PROX.key(), 0)
    assert evidence + loss.skipped.get(PROX.key(), 0) == sent  # all of it reached the recorder
    assert 0 < evidence * MB <= EVIDENCE_BYTES
    assert loss.skipped.get(PROX.key(), 0) > 0
    # no valid message of the run lost to the flood (log lines go out on a dropping publisher)
    assert loss.dropped == 0
    assert [
        s for s in loss.streams if s.missing and topic_for_key(s.key).delivery == "control"
    ] == []
    assert f"skipped {loss.skipped_total}" in stdout  # the recorder's loss line in the run summary
    grown = (flood_out / "run.mcap").stat().st_size - (quiet_out / "run.mcap").stat().st_size
    assert grown <= EVIDENCE_BYTES + 4 * 2**20
