"""Keeping the CPUs out of deep idle states while a latency-critical process runs.

A CPU that idles between two camera frames (45 ms) sleeps deeply, or, in a virtual machine,
gives its core back to the host; waking it and refilling its caches costs far more than the
work itself. Measured on a 2-core VM at 22 Hz: the bare-Zenoh path camera -> vision -> motion
-> wheels took 1.7-2.1 ms with idle CPUs and 0.74-1.31 ms with CPUs held awake (depending on
what the host ran beside it); nad's path 2.9-3.6 ms and 1.6-2.8 ms. The price: idle CPUs spin
instead of sleeping (power, heat, and CPU time a shared host bills).

Linux's PM QoS interface does it: while a process holds ``/dev/cpu_dma_latency`` open with a
32-bit 0 written to it, no CPU enters an idle state with a wake-up latency above 0 us; closing
the file (or the process ending) lifts the request. Writing needs root or write access to the
device. It is system-wide: one holder serves every process of the machine.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

CPU_DMA_LATENCY = Path("/dev/cpu_dma_latency")


class CpuAwake:
    """``with CpuAwake() as awake:`` holds the request; ``awake.held`` says whether it took,
    ``awake.reason`` why not (the device and the error), ``awake.describe()`` either in a line."""

    def __init__(self, device: Path | None = None, max_latency_us: int = 0):
        if max_latency_us < 0:
            raise ValueError(f"max_latency_us must be >= 0, got {max_latency_us}")
        self.device = CPU_DMA_LATENCY if device is None else device
        self.max_latency_us = max_latency_us
        self._fd: int | None = None
        self.reason = ""

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> CpuAwake:
        try:
            fd = os.open(self.device, os.O_WRONLY)
        except OSError as err:
            self.reason = f"{self.device}: {err.strerror}"
            return self
        try:
            os.write(fd, struct.pack("<i", self.max_latency_us))
        except OSError as err:
            os.close(fd)
            self.reason = f"{self.device}: {err.strerror}"
            return self
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def describe(self) -> str:
        if self.held:
            return f"low latency: CPUs kept out of idle states deeper than {self.max_latency_us} us ({self.device})"
        return f"low latency not available ({self.reason}); running with the CPUs' own idle states"
