"""Start processes for tests and make sure every one of them ends, also when a test fails."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from nad.tools.launch import processes
from nad.tools.launch.processes import free_port

__all__ = [
    "NAD",
    "REPO",
    "ProcessGroup",
    "bus_env",
    "free_port",
    "nad",
    "router_args",
    "wait_listening",
]

REPO = Path(__file__).resolve().parents[2]
PY = sys.executable
# the ``nad`` command, run from the checkout by the interpreter the tests run in
NAD = (PY, "-m", "nad.tools.nad")


def nad(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    """``nad ARGS`` to its end, its output captured as text."""
    return subprocess.run([*NAD, *args], capture_output=True, text=True, cwd=REPO, timeout=timeout)


def wait_listening(port: int, timeout_s: float = 10.0) -> None:
    if not processes.wait_listening(port, timeout_s):
        raise TimeoutError(f"nothing listening on 127.0.0.1:{port} after {timeout_s} s")


class ProcessGroup:
    """Processes started by one test; ``stop_all`` ends each by its own handle."""

    def __init__(self, log_dir: Path):
        self.log_dir = log_dir
        self.procs: list[tuple[str, subprocess.Popen]] = []

    def start(self, name: str, args: list[str], env: dict | None = None) -> subprocess.Popen:
        full_env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
        with (
            open(self.log_dir / f"{name}.out", "wb") as out,
            open(self.log_dir / f"{name}.err", "wb") as err,
        ):
            p = subprocess.Popen(args, stdout=out, stderr=err, cwd=REPO, env=full_env)
        self.procs.append((name, p))
        return p

    def python(self, name: str, *args: str, env: dict | None = None) -> subprocess.Popen:
        return self.start(name, [PY, *args], env=env)

    def service(self, name: str, *args: str, env: dict | None = None) -> subprocess.Popen:
        """The service NAME (``python -m nad.services.NAME ARGS``) as NAME."""
        return self.python(name, "-m", f"nad.services.{name}", *args, env=env)

    def nad(self, name: str, *args: str, env: dict | None = None) -> subprocess.Popen:
        """``nad ARGS`` as NAME."""
        return self.start(name, [*NAD, *args], env=env)

    def output(self, name: str) -> str:
        return (self.log_dir / f"{name}.out").read_text(errors="replace")

    def errors(self, name: str) -> str:
        return (self.log_dir / f"{name}.err").read_text(errors="replace")

    def stop_all(self, timeout_s: float = 5.0) -> None:
        for _, p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        for _, p in reversed(self.procs):
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)


def router_args(port: int) -> list[str]:
    return [
        "-m",
        "nad.services.router",
        "--listen",
        f"tcp/127.0.0.1:{port}",
        "--log-level",
        "warning",
    ]


def bus_env(port: int) -> dict[str, str]:
    """Environment that points every node at the test's own router."""
    return {"NAD_CONNECT": f"tcp/127.0.0.1:{port}", "NAD_MODE": "client"}
