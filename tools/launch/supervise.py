"""Supervision of a run's processes: a service that dies is started again with the same command
line, a bounded number of times, and every restart is reported.

In lockstep the simulator is the clock: while a restarted service comes up, the run holds the
simulator (SIGSTOP, at most ``HOLD_S``) so no tick passes without it. The tick in flight when it
died is the only one its peers miss: they wait for it up to their lockstep timeout, then go on
without it (each says so in its log).
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from nad.services.runtime.service import EXIT_USAGE
from nad.tools.launch.processes import Launcher, describe_exit

HOLD_S = 15.0  # longest hold of the lockstep clock for a restarted service


@dataclass(frozen=True)
class Restart:
    """A service restarted during a run: how it ended, at which organization step, which attempt."""

    name: str
    how: str  # how the process ended
    step: int  # the organization's last step seen when it was noticed
    attempt: int


@dataclass
class Supervisor:
    """Restarts the services that die during a run, within each one's allowance, holding the
    lockstep clock while a restarted one comes up."""

    launcher: Launcher
    policy: dict[str, int]  # service -> restarts allowed (absent: a death ends the run)
    # arguments a restart adds to the same command line (the state a new life needs)
    extra_args: Callable[[str], tuple[str, ...]] = lambda _name: ()
    restarts: list[Restart] = field(default_factory=list)
    held: list[str] = field(default_factory=list)  # restarted services the clock is held for
    held_since: float | None = None
    holds: list[tuple[str, float]] = field(default_factory=list)  # (services, seconds held)

    def check(self, step: int) -> tuple[str, int] | None:
        """Restart what died and may be restarted; the first death that ends the run, if any."""
        for name, rc in self.launcher.exited():
            allowed = self.policy.get(name, 0)
            done = self.launcher.services[name].restarts
            if done >= allowed or rc == EXIT_USAGE:  # a refused input is not cured by a restart
                return name, rc
            r = Restart(name, describe_exit(rc), step, done + 1)
            self.launcher.restart(name, self.extra_args(name))
            self.restarts.append(r)
            print(
                f"nad run: {name} {r.how} near step {step}; restarted with the same command line "
                f"({r.attempt} of {allowed})",
                file=sys.stderr,
                flush=True,
            )
        return None

    def hold_clock(self, clock: str, names: list[str]) -> None:
        """Stop the clock process until ``names`` are back (see :meth:`release_clock`)."""
        proc = self.launcher.services[clock].proc
        if proc.poll() is None and self.held_since is None:
            os.kill(proc.pid, signal.SIGSTOP)
            self.held_since = time.monotonic()
        self.held += [n for n in names if n not in self.held]

    def release_clock(self, clock: str, back: Callable[[str], bool], force: bool = False) -> None:
        """Let the clock go on once every held-for service is ``back`` (or after HOLD_S)."""
        if self.held_since is None:
            return
        waited = time.monotonic() - self.held_since
        if not force and waited < HOLD_S and not all(back(n) for n in self.held):
            return
        proc = self.launcher.services[clock].proc
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGCONT)
        self.holds.append((", ".join(self.held), waited))
        if not force:
            print(
                f"nad run: {clock} held {waited:.1f} s for {', '.join(self.held)}"
                + ("" if waited < HOLD_S else " (gave up waiting)"),
                file=sys.stderr,
                flush=True,
            )
        self.held, self.held_since = [], None

    def lines(self) -> list[str]:
        if not self.restarts:
            return ["restarts: none"]
        return (
            ["restarts"]
            + [
                f"  {r.name:<13} {r.how} near step {r.step}; restart {r.attempt}"
                for r in self.restarts
            ]
            + [f"  the lockstep clock was held {s:.1f} s for {names}" for names, s in self.holds]
        )
