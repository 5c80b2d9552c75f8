"""Task 1A over a secure bus: ``nad run --secure DIR`` with a TLS router (mutual TLS, a user per
process, the access control of ``nad secure-bus``), certificates made at test time."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from functools import partial
from pathlib import Path

import pytest

from nad.bus_schemas.registry import TOPICS
from nad.services.runtime import BusSettings, Node
from tests.helpers.procs import REPO, free_port, wait_listening
from tests.helpers.runs import nad_run
from tests.helpers.secure_bus import make_secure_dir
from tests.security.test_attacks import variants


def _secure_run(
    folder: Path, started: list, *extra: str
) -> tuple[subprocess.CompletedProcess, Path, Path]:
    """``nad run --secure DIR EXTRA`` to its end: (the process, the secure folder, the --out folder)."""
    secure = make_secure_dir(folder / "secure", 7447)  # nad run gives the router a free port
    run = nad_run(
        folder / "run",
        "--secure",
        str(secure),
        *extra,
        "--timeout",
        "120",
        "--no-plots",
        started=started,
    )
    return run.proc, secure, run.out


CREDENTIALS = ("--scenario", "task1a")
COMPOSED = ("--composed",)
JOBS = {
    "test_the_services_with_their_credentials_complete_task_1a": CREDENTIALS,
    "test_a_composed_run_logs_in_as_its_one_user_and_completes_task_1a": COMPOSED,
}


def queue_ahead(runs, items) -> None:
    """The runs judged by themselves queued at the session's start (tests/conftest.py)."""
    for item in items:
        extra = JOBS.get(item.originalname)
        if extra == COMPOSED:
            extra = (*COMPOSED, item.callspec.params["composition"])
        if extra:
            runs.job(("secure", *extra), partial(_secure_run_of, extra))


def _secure_run_of(extra: tuple[str, ...], folder: Path, started: list):
    return _secure_run(folder, started, *extra)


def test_the_services_with_their_credentials_complete_task_1a(lockstep_run):
    r, folder, _out = lockstep_run.result(
        ("secure", *CREDENTIALS), partial(_secure_run_of, CREDENTIALS)
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "bus: router on tls/127.0.0.1:" in r.stderr
    assert f"--zenoh-config {folder / 'operator.json5'}" in r.stderr
    assert "goal deliver reached" in r.stdout
    assert "deliver: yes, green inside lightblue" in r.stdout
    assert "restarts: none" in r.stdout


@pytest.mark.parametrize(
    ("composition", "logs"),
    [("robot", {"router", "recorder", "robot", "sim"}), ("world", {"router", "recorder", "world"})],
)
def test_a_composed_run_logs_in_as_its_one_user_and_completes_task_1a(
    lockstep_run, composition, logs
):
    """nad run --secure --composed: nad-robot logs in as ``robot`` (``world`` with the simulator
    in it), whose grants are the union of its members' (the access control derived from the
    dataflow), and the goal is reached."""
    extra = (*COMPOSED, composition)
    r, _folder, out = lockstep_run.result(("secure", *extra), partial(_secure_run_of, extra))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "deliver: yes, green inside lightblue" in r.stdout and "restarts: none" in r.stdout
    assert {p.stem for p in (out / "logs").glob("*.log")} == logs


def _attack(
    folder: Path, user: str, exprs: list[str], stop: threading.Event, rounds: list[int]
) -> None:
    """As ``user``, put and delete on every key of ``exprs`` at 100 Hz until ``stop``; ``rounds`` counts."""
    node = Node(
        user,
        alive=False,
        bus_log=False,
        settings=BusSettings.from_env(
            env={}, zenoh_config_file=str(folder / f"{user}.json5"), connect_timeout_s=10
        ),
    )
    node.open()
    try:
        wheels = b'{"header":{"stamp":0,"seq":0,"source":"x"},"left":0.5,"right":-0.5}'
        while not stop.is_set():
            t0 = time.monotonic()
            for expr in exprs:
                node.session.put(expr, wheels)
                node.session.delete(expr)
            rounds[0] += 1
            stop.wait(max(0.0, 0.01 - (time.monotonic() - t0)))
    finally:
        node.close()


def test_task_1a_is_reached_while_the_operator_and_vision_logins_attack_every_pattern(tmp_path):
    """The issue's acceptance: an attacker with the operator's and the vision's logins puts and
    deletes on every key pattern at 100 Hz (each round every key's variants) through the run."""
    port = free_port()
    folder = make_secure_dir(tmp_path / "secure", port)
    out = tmp_path / "run"
    run = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "nad.tools.nad",
            "run",
            "--secure",
            str(folder),
            "--scenario",
            "task1a",
            "--out",
            str(out),
            "--timeout",
            "150",
            "--no-plots",
            "--port",
            str(port),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    stop = threading.Event()
    rounds = [0]
    exprs = [e for t in TOPICS if not t.query for e in (t.key(), *variants(t.key()))]

    try:
        wait_listening(port, 30)
        attackers = [
            threading.Thread(target=_attack, args=(folder, u, exprs, stop, rounds), daemon=True)
            for u in ("operator", "vision")
        ]
        for a in attackers:
            a.start()
        stdout, stderr = run.communicate(timeout=300)
    finally:
        stop.set()
        if run.poll() is None:
            run.kill()
            run.communicate()
    for a in attackers:
        a.join(timeout=10)
    assert rounds[0] > 100, f"the attack made only {rounds[0]} rounds"
    assert run.returncode == 0, stdout[-3000:] + stderr[-3000:]
    assert "deliver: yes, green inside lightblue" in stdout
