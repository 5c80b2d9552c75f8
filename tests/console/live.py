"""Helpers of the console's browser tests: Debian's chromium through Playwright, a bus watcher,
and the page's view of the network."""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from nad.services.console.states import classify_all
from nad.services.runtime import BusSettings, Node
from nad.tools.launch.processes import stop_process  # noqa: F401  (re-exported for the browser tests)

CHROMIUM = Path("/usr/bin/chromium")
needs_chromium = pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason="/usr/bin/chromium is absent: .ci/run installs Debian's chromium (apt-get install chromium)",
)

# Every neuron's label and state as the page shows them, and the step they belong to.
SHOWN_JS = """() => {
  const svg = document.querySelector('#network');
  const states = {};
  for (const g of svg.querySelectorAll('.neuron')) states[g.dataset.label] = g.dataset.state;
  return {step: svg.dataset.step === undefined ? null : Number(svg.dataset.step), states};
}"""
LETTER = {"i": "inactive", "m": "motivated", "e": "excited"}


@contextlib.contextmanager
def browser() -> Iterator[Any]:
    """Headless Debian chromium; never a browser that Playwright downloads."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        # Playwright's 30 s launch bound was exceeded on a loaded host; 90 s still ends a hung start
        b = p.chromium.launch(
            executable_path=str(CHROMIUM),
            timeout=90_000,
            args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
        )
        try:
            yield b
        finally:
            b.close()


class BusWatch:
    """The test's own view of the bus: every org/state by step, goal statuses."""

    def __init__(self, port: int, labels: list[str]):
        self.labels = labels
        self.node = Node(
            "console-test", settings=BusSettings(connect=(f"tcp/127.0.0.1:{port}",)), alive=False
        )
        self.by_step: dict[int, str] = {}
        self.latest: tuple[int, str, list[float]] | None = None
        self.statuses: list[Any] = []
        self.arrivals: list[tuple[float, int]] = []  # (monotonic time, step) of every org/state
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def __enter__(self) -> BusWatch:
        self.node.open()
        self.node.subscribe("org/state", self._on_state)
        self.node.subscribe("org/goal/status", lambda m, _k: self.statuses.append(m))
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.node.close()

    def _loop(self) -> None:
        while not self._stop.is_set():
            self.node.poll(0.05)

    def _on_state(self, msg, _key) -> None:
        if self.latest is not None and msg.step < self.latest[0]:
            self.by_step.clear()  # a new organization counts from 0 again
        codes = classify_all(msg.u, msg.m)
        self.by_step[msg.step] = codes
        self.arrivals.append((time.monotonic(), msg.step))
        self.latest = (msg.step, codes, list(msg.u))

    def step_at(self, t: float) -> int | None:
        """The newest step the bus had delivered by monotonic time ``t``."""
        steps = [step for when, step in self.arrivals if when <= t]
        return steps[-1] if steps else None

    def states_at(self, step: int) -> dict[str, str] | None:
        codes = self.by_step.get(step)
        return (
            None
            if codes is None
            else {lbl: LETTER[c] for lbl, c in zip(self.labels, codes, strict=True)}
        )
