"""Lockstep: a clock-driven chain of three toy nodes computes the same thing in every run."""

from __future__ import annotations

import json
import random
import time

from nad.bus_schemas import UNSTAMPED, Clock, Proximity
from nad.services.runtime import Node, TimeMode
from nad.services.runtime.ticker import LockstepGate

TICKS = 60


def _drive(procs, tag: str) -> list[tuple[int, float, float]]:
    for role in "abc":
        procs.python(f"{tag}_{role}", "-m", "tests.helpers.toy_chain", role, tag)
    outputs: list[tuple[int, float, float]] = []
    rng = random.Random(7)
    with Node(
        "driver", robot=tag
    ) as node:  # the run's own robot: no token of an earlier run counts
        got: dict[int, object] = {}
        node.subscribe("sensors/gripper", lambda m, _k: got.__setitem__(m.header.stamp, m))
        clock = node.publisher("clock")
        prox = node.publisher("sensors/proximity")
        # the whole chain up (each token comes after its node's subscriptions), and the driver's
        # own subscription known at the router: nothing of the first tick goes to nobody
        assert not node.wait_for({"toy_a", "toy_b", "toy_c"}, timeout_s=20), (
            "the chain never came up"
        )
        node.sync()
        for k in range(TICKS):
            stamp = (k + 1) * 45_000_000
            clock.publish(Clock(header=UNSTAMPED, tick=k, dt=0.045), stamp)
            prox.publish(
                Proximity(
                    header=UNSTAMPED,
                    values=[rng.randrange(1024) for _ in range(8)],
                    angles=[0.0] * 8,
                ),
                stamp,
            )
            t_end = time.monotonic() + 10
            while stamp not in got and time.monotonic() < t_end:
                node.poll(0.01)
            assert stamp in got, f"tick {k} never came back"
            m = got[stamp]
            outputs.append((k, m.arm, m.opening))
    for _, p in procs.procs[-3:]:
        p.terminate()
    return outputs


def test_chain_is_deterministic_under_load(bus, procs):
    first = _drive(procs, "run1")
    # Second run with the machine loaded by a busy process.
    procs.python("burner", "-c", "import time\nt=time.time()+60\nwhile time.time()<t: pass")
    second = _drive(procs, "run2")
    assert [k for k, _, _ in first] == list(range(TICKS))  # no tick skipped
    assert [o for _, _, o in first] == [float(k) for k in range(TICKS)]
    assert first == second
    assert len({a for _, a, _ in first}) > TICKS // 2  # the outputs really vary


def test_gate_waits_for_inputs_and_fires_in_order():
    now = [0.0]
    gate = LockstepGate({"a": 0, "b": 1}, timeout_s=1.0, now=lambda: now[0])
    gate.on_clock(0, 100, 0.1)
    assert gate.ready() == []  # a missing; b not required on the first tick
    gate.on_input("a", 100, "a0")
    ((tick, msgs),) = gate.ready()
    assert tick.index == 0 and msgs == {"a": "a0"} and tick.missing == ()
    gate.on_input("a", 200, "a1")  # early: before its clock
    gate.on_clock(1, 200, 0.1)
    assert gate.ready() == []  # b of tick 0 still missing
    gate.on_input("b", 100, "b0")
    ((tick, msgs),) = gate.ready()
    assert tick.index == 1 and msgs == {"a": "a1", "b": "b0"}


def test_gate_fires_late_with_a_report_instead_of_hanging():
    now = [0.0]
    gate = LockstepGate({"a": 0}, timeout_s=1.0, now=lambda: now[0])
    gate.on_clock(5, 500, 0.1)
    assert gate.ready() == []
    now[0] = 1.5
    ((tick, msgs),) = gate.ready()
    assert tick.index == 5 and tick.missing == ("a",) and msgs == {}
    assert gate.late_fires == 1
    gate.on_clock(5, 500, 0.1)  # a repeated clock does not fire twice
    assert gate.ready() == []


def test_time_mode_values_are_stable():
    assert json.dumps([m.value for m in TimeMode]) == '["wall", "sim", "lockstep"]'


def test_inputs_without_a_clock_do_not_grow_without_bound():
    from nad.services.runtime.ticker import MAX_EARLY_TICKS

    gate = LockstepGate({"a": 0}, timeout_s=1.0, now=lambda: 0.0)
    for stamp in range(MAX_EARLY_TICKS + 50):
        gate.on_input("a", stamp, stamp)
    assert len(gate._by_stamp) == MAX_EARLY_TICKS and gate.stale == 50
    gate.on_clock(0, MAX_EARLY_TICKS + 49, 0.1)  # the newest ones are still there
    ((tick, msgs),) = gate.ready()
    assert msgs == {"a": MAX_EARLY_TICKS + 49}
