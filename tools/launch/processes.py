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
        with (
            contextlib.suppress(OSError),
            socket.create_connection(("127.0.0.1", port), timeout=0.2),
        ):
            return True
        time.sleep(0.05)
    return False


CLEAN_EXITS = (0, -15, 143)  # done, or stopped by SIGTERM


def describe_exit(rc: int) -> str:
    """``exit code 1`` or ``killed by SIGKILL``: what a dead process's return code means."""
    if rc < 0:
        with contextlib.suppress(ValueError):
            return f"killed by {signal.Signals(-rc).name}"
        return f"killed by signal {-rc}"
    return f"exit code {rc}"


@dataclass
class Launched:
    """One service of a run: how it was started (a restart uses the same) and what became of it."""

    name: str
    module: str
    args: tuple[str, ...]
    proc: subprocess.Popen
    exits: list[int] = field(default_factory=list)  # return codes of earlier, dead incarnations

    @property
    def restarts(self) -> int:
        return len(self.exits)


@dataclass
class Launcher:
    """Processes of one run; logs go to ``log_dir/<name>.log`` (a restart appends to it)."""

    log_dir: Path
    env: dict[str, str] = field(default_factory=dict)
    services: dict[str, Launched] = field(default_factory=dict)

    def start(self, name: str, module: str, *args: str) -> subprocess.Popen:
        self.services[name] = Launched(name, module, args, self._spawn(name, module, args, "wb"))
        return self.services[name].proc

    def restart(self, name: str, extra: tuple[str, ...] = ()) -> subprocess.Popen:
        """Start a dead service again with the same module, arguments and environment (and
        ``extra`` arguments that carry state into this life only)."""
        svc = self.services[name]
        svc.exits.append(svc.proc.wait())
        with open(self.log_dir / f"{name}.log", "ab") as log:
            log.write(f"--- restarted after {describe_exit(svc.exits[-1])} ---\n".encode())
        svc.proc = self._spawn(name, svc.module, (*svc.args, *extra), "ab")
        return svc.proc

    def _spawn(self, name: str, module: str, args: tuple[str, ...], mode: str) -> subprocess.Popen:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, "PYTHONUNBUFFERED": "1", **self.env}
        with open(self.log_dir / f"{name}.log", mode) as log:
            # tools.child: the service dies with this process, whatever ends it. A process
            # group of its own: a Ctrl-C at the terminal reaches this process only, which stops
            # the services in their stages. Not a session of its own: with the kernel's
            # autogroup scheduling that made each service a scheduling group of its own, and on
            # a shared 2-core host the world process of 12 robots then got 2.5x less CPU (its
            # ticks took 38 s instead of 15-16 s, load 11, 3 runs each way).
            return subprocess.Popen(
                [sys.executable, "-m", "nad.tools.launch.child", module, *args],
                stdin=subprocess.DEVNULL,  # a background group never reads the terminal
                stdout=log,
                stderr=subprocess.STDOUT,
                env=env,
                process_group=0,
            )

    def names(self) -> list[str]:
        return list(self.services)

    def exited(self) -> list[tuple[str, int]]:
        """Services whose current process has ended, with its return code."""
        return [
            (n, s.proc.returncode) for n, s in self.services.items() if s.proc.poll() is not None
        ]

    def clean_exits(self, name: str) -> bool:
        """Every incarnation of ``name`` ended cleanly (or is still running)."""
        svc = self.services[name]
        codes = [*svc.exits, *([] if svc.proc.poll() is None else [svc.proc.returncode])]
        return all(rc in CLEAN_EXITS for rc in codes)

    def stop(self, name: str, timeout_s: float = 10.0) -> int | None:
        svc = self.services.get(name)
        return None if svc is None else stop_process(svc.proc, timeout_s)

    def stop_all(self, stages: list[list[str]] | None = None, timeout_s: float = 10.0) -> None:
        """Stop the services stage by stage (default: one at a time, newest first), then
        anything no stage named."""
        self.stop_stages(stages or [[name] for name in reversed(self.services)], timeout_s)
        stop_processes([svc.proc for svc in self.services.values()], timeout_s)

    def stop_stages(self, stages: list[list[str]], timeout_s: float = 10.0) -> None:
        """Stop only the named services, stage by stage: every service of a stage is asked at
        once, and the next stage starts when all of them have ended."""
        for stage in stages:
            stop_processes([self.services[n].proc for n in stage if n in self.services], timeout_s)

    def log_text(self, name: str) -> str:
        path = self.log_dir / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def log_tail(self, name: str, lines: int = 15) -> str:
        """The last lines of the service's log (its stdout and stderr), or a note that it is empty."""
        text = self.log_text(name).splitlines()[-lines:]
        return "\n".join(text) if text else f"(logs/{name}.log is empty: it printed nothing)"


def stop_process(p: subprocess.Popen, timeout_s: float = 10.0) -> int:
    """SIGTERM, then SIGKILL after ``timeout_s``; the exit code."""
    stop_processes([p], timeout_s)
    return p.returncode


def stop_processes(procs: list[subprocess.Popen], timeout_s: float = 10.0) -> None:
    """SIGTERM to each running one at once, then SIGKILL to any still running after ``timeout_s``."""
    running = [p for p in procs if p.poll() is None]
    for p in running:
        p.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + timeout_s
    for p in running:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)
