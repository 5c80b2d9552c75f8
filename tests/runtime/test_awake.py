"""--low-latency: the PM QoS request is written, held for the run and lifted; a refusal is said."""

from __future__ import annotations

import os
import struct
from types import SimpleNamespace

import pytest

from nad.services.runtime import awake
from nad.services.runtime.awake import CpuAwake
from nad.services.runtime.service import make_parser, run_service
from tests.helpers.waits import poll_until


def test_the_request_is_a_32_bit_zero_held_until_the_block_ends(tmp_path):
    device = tmp_path / "cpu_dma_latency"  # a plain file stands in for the device
    device.write_bytes(b"")
    with CpuAwake(device) as held:
        assert (
            held.held and "deeper than 0 us" in held.describe() and str(device) in held.describe()
        )
        fd = held._fd
        assert struct.unpack("<i", device.read_bytes()) == (0,)
    assert not held.held
    with pytest.raises(OSError):
        os.fstat(fd)  # closed: the kernel lifts the request with the last close


def test_a_device_that_cannot_be_opened_is_named_and_nothing_is_held(tmp_path):
    with CpuAwake(tmp_path / "missing") as held:
        assert not held.held
        assert str(tmp_path / "missing") in held.reason and "No such file" in held.reason
        assert held.describe().startswith("low latency not available")
    with pytest.raises(ValueError, match="max_latency_us"):
        CpuAwake(max_latency_us=-1)


class _OneShot:
    """An own-loop service that records whether the CPUs were held while it ran."""

    def __init__(self, device):
        self.device, self.seen = device, None

    def run(self) -> None:
        self.seen = self.device.read_bytes()

    def close(self) -> None:
        pass


@pytest.mark.parametrize("flag", [True, False])
def test_a_service_holds_the_request_while_it_runs_only_with_low_latency(
    bus, tmp_path, monkeypatch, capfd, flag
):
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    monkeypatch.setattr(awake, "CPU_DMA_LATENCY", device)
    loop = _OneShot(device)
    parser = make_parser("nad-test", "test")
    rc = run_service("lowlat", parser, lambda node, args: loop, ["--low-latency"] if flag else [])
    assert rc == 0
    assert loop.seen == (struct.pack("<i", 0) if flag else b"")
    said = [
        line for line in capfd.readouterr().err.splitlines() if "low latency" in line
    ]  # its log
    assert (len(said) == 1 and str(device) in said[0]) if flag else not said


def test_nad_run_says_whether_it_holds_the_request(tmp_path, monkeypatch, capsys):
    from nad.tools.launch import run_cli

    monkeypatch.setattr(awake, "CPU_DMA_LATENCY", tmp_path / "none")
    monkeypatch.setattr(run_cli, "_run", lambda args: 7)
    assert run_cli.cmd_run(SimpleNamespace(low_latency=True)) == 7
    assert "low latency not available" in capsys.readouterr().err


def test_the_router_says_whether_it_holds_the_request(procs):
    from tests.helpers.procs import free_port, router_args, wait_listening

    port = free_port()
    procs.python("router", *router_args(port)[:-2], "--log-level", "info", "--low-latency")
    wait_listening(port)
    poll_until(lambda: "low latency" in procs.errors("router"), 10, 0.05)
    line = next(x for x in procs.errors("router").splitlines() if "low latency" in x)
    assert "/dev/cpu_dma_latency" in line  # held, or not available with the reason
