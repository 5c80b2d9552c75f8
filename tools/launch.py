"""Start the system's services as separate processes on one machine, and stop them in order."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_listening(port: int, timeout_s: float = 15.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.2):
            return True
        time.sleep(0.05)
    return False


@dataclass
class Launcher:
    """Processes of one run; logs go to ``log_dir/<name>.log``."""

    log_dir: Path
    env: dict[str, str] = field(default_factory=dict)
    procs: list[tuple[str, subprocess.Popen]] = field(default_factory=list)

    def start(self, name: str, module: str, *args: str) -> subprocess.Popen:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, "PYTHONUNBUFFERED": "1", **self.env}
        with open(self.log_dir / f"{name}.log", "wb") as log:
            # tools.child: the service dies with this process, whatever ends it.
            p = subprocess.Popen([sys.executable, "-m", "tools.child", module, *args], stdout=log,
                                 stderr=subprocess.STDOUT, env=env, start_new_session=True)
        self.procs.append((name, p))
        return p

    def exited(self) -> list[tuple[str, int]]:
        return [(n, p.returncode) for n, p in self.procs if p.poll() is not None]

    def stop(self, name: str, timeout_s: float = 10.0) -> int | None:
        for n, p in self.procs:
            if n == name:
                return stop_process(p, timeout_s)
        return None

    def stop_all(self, order: list[str] | None = None, timeout_s: float = 10.0) -> None:
        names = order or [n for n, _ in reversed(self.procs)]
        for name in names:
            self.stop(name, timeout_s)
        for _, p in self.procs:  # anything not named in the order
            stop_process(p, timeout_s)

    def log_tail(self, name: str, lines: int = 15) -> str:
        path = self.log_dir / f"{name}.log"
        if not path.exists():
            return ""
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])


def stop_process(p: subprocess.Popen, timeout_s: float = 10.0) -> int:
    """SIGTERM, then SIGKILL after ``timeout_s``; the exit code."""
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)
    return p.returncode
