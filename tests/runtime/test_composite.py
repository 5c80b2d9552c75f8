"""A composed process's nodes: what one member publishes on a local key reaches the others in
memory (the very message, after the publishing handler returned) and the bus as well, under the
same key and source; a local key is never subscribed on the bus."""

from __future__ import annotations

import threading
import time

import msgspec

from nad.bus_schemas import UNSTAMPED, ArmCommand, Behaviors, WheelCommand
from nad.services.runtime import Node, TimeMode
from nad.services.runtime.composite import Composite, LocalTee


def _behaviors(step: int) -> Behaviors:
    return Behaviors(
        header=UNSTAMPED, step=step, active=[], target_color="green", ground_color=None
    )


def test_a_local_key_goes_to_the_members_in_memory_and_to_the_bus(bus):
    composite = Composite("pair", {"org/behaviors"}, robot="khepera").open()
    heard_on_bus: list[Behaviors] = []
    in_memory: list[tuple[Behaviors, bool]] = []
    try:
        org, vision = composite.member("organization").open(), composite.member("vision").open()
        with Node("observer", alive=False, bus_log=False) as observer:
            observer.subscribe("org/behaviors", lambda m, _k: heard_on_bus.append(m))
            pub = org.publisher("org/behaviors")
            assert isinstance(pub, LocalTee)
            inside = threading.local()
            vision.subscribe(
                "org/behaviors", lambda m, _k: in_memory.append((m, getattr(inside, "on", False)))
            )
            sent = []

            def publish_from_a_handler() -> None:  # as a tick handler would
                inside.on = True
                sent.append(pub.publish(_behaviors(len(sent)), stamp=1000 + len(sent)))
                inside.on = False

            org.every(0.01, publish_from_a_handler)
            pub.wait_matched(10)
            loop = threading.Thread(target=composite.run, daemon=True)
            loop.start()
            deadline = time.monotonic() + 10
            while (len(in_memory) < 3 or len(heard_on_bus) < 3) and time.monotonic() < deadline:
                observer.poll(0.05)
            # an outsider's message on the key: the members hear their own member only
            outsider = observer.publisher("org/behaviors", source="outsider")
            outsider.publish(_behaviors(99), stamp=5)
            observer.poll(0.3)
            composite.stop()
            loop.join(5)
    finally:
        composite.close()
    assert len(in_memory) >= 3 and len(heard_on_bus) >= 3
    assert all(
        m is s for (m, _), s in zip(in_memory, sent, strict=False)
    )  # the object itself, no decode
    assert not any(during for _, during in in_memory)  # never inside the publisher's handler
    assert [m.header.stamp for m in heard_on_bus[:3]] == [1000, 1001, 1002]
    assert {m.header.source for m in heard_on_bus if m.step != 99} == {"organization"}
    assert all(m.header.source != "outsider" for m, _ in in_memory)


def test_a_composite_of_several_robots_hands_over_each_hosted_robots_keys_only(bus):
    composite = Composite("world", {"org/behaviors"}, robot="khepera", robots=("r1", "r2"))
    composite.open()
    try:
        org = composite.member("organization", robot="r2").open()
        vision = composite.member("vision", robot="r2").open()
        pub = org.publisher("org/behaviors")
        assert isinstance(pub, LocalTee) and pub.key == "nad/r2/org/behaviors"
        assert vision.log.name == "r2/vision"  # its lines told apart from r1's vision
        heard: list[Behaviors] = []
        vision.subscribe("org/behaviors", lambda m, _k: heard.append(m))
        sent = pub.publish(_behaviors(1), stamp=7)
        composite.poll(1.0)
        assert heard and heard[0] is sent  # in memory, the object itself
        # a robot this process does not host: its keys stay on the bus
        assert composite.is_local("org/behaviors", "nad/r2/org/behaviors")
        assert not composite.is_local("org/behaviors", "nad/r3/org/behaviors")
        assert not isinstance(
            composite.member("organization", robot="r3").open().publisher("org/behaviors"), LocalTee
        )
    finally:
        composite.close()


class _Puts:
    """Stands in for a declared Zenoh publisher: records each put, in order, in a shared list."""

    def __init__(self, key: str, log: list[str]):
        self.key, self.log = key, log

    def put(self, payload: bytes) -> None:
        self.log.append(f"{self.key} {msgspec.json.decode(payload)['header']['seq']}")

    def undeclare(self) -> None:
        pass


def _chain(time_mode: TimeMode) -> list[str]:
    """A member publishes org/behaviors (read by another member in memory) and then cmd/arm;
    the reader answers each behaviors with cmd/wheels. The bus puts in the order made."""
    composite = Composite("pair", {"org/behaviors"}, robot="khepera", time_mode=time_mode)
    composite.open()
    puts: list[str] = []
    try:
        org, motion = composite.member("organization").open(), composite.member("motion").open()
        pubs = {s: org.publisher(s) for s in ("org/behaviors", "cmd/arm")}
        pubs["cmd/wheels"] = motion.publisher("cmd/wheels")
        for suffix, pub in pubs.items():
            pub._pub = _Puts(suffix, puts)  # type: ignore[assignment]

        def answer(m: Behaviors, _key: str) -> None:
            pubs["cmd/wheels"].publish(
                WheelCommand(header=UNSTAMPED, left=1, right=1), m.header.stamp
            )

        motion.subscribe("org/behaviors", answer)
        for step in range(2):
            pubs["org/behaviors"].publish(_behaviors(step), stamp=10 + step)
            pubs["cmd/arm"].publish(ArmCommand(header=UNSTAMPED, position="high"), stamp=10 + step)
            composite.poll(0.5)
    finally:
        composite.close()
    return puts


def test_off_lockstep_the_bus_puts_wait_for_the_hand_offs_in_lockstep_they_do_not(bus):
    # wall time: the reader's wheel command goes out before what was published with the
    # behaviors it answers; every message once, each key in order with its own seq
    assert _chain(TimeMode.WALL) == [
        "cmd/wheels 0",
        "org/behaviors 0",
        "cmd/arm 0",
        "cmd/wheels 1",
        "org/behaviors 1",
        "cmd/arm 1",
    ]
    # lockstep: each put at its publish, as before
    assert _chain(TimeMode.LOCKSTEP) == [
        "org/behaviors 0",
        "cmd/arm 0",
        "cmd/wheels 0",
        "org/behaviors 1",
        "cmd/arm 1",
        "cmd/wheels 1",
    ]


def test_warm_ups_run_for_their_robot_only_when_kept_warm_and_a_failing_one_stops():
    # no bus: the warm-ups are the composite's own bookkeeping (the session is never opened)
    composite = Composite("world", set(), robot="r1", robots=("r2",))
    ran: list[str] = []
    composite.on_warm_up("r1", lambda: ran.append("r1 vision"))
    composite.on_warm_up("r2", lambda: ran.append("r2 vision"))

    def broken() -> None:
        ran.append("r1 broken")
        raise RuntimeError("boom")

    composite.on_warm_up("r1", broken)
    composite.warm_up("r1")
    assert ran == []  # not kept warm (no --low-latency): nothing runs
    composite.keep_warm = True
    composite.warm_up("r1")
    composite.warm_up("r1")
    composite.warm_up("r2")
    # r1's broken warm-up ran once, was counted and not run again; r2's ran only for r2
    assert ran == ["r1 vision", "r1 broken", "r1 vision", "r2 vision"]
    assert composite.drops.handler_errors == 1


def test_work_after_the_hand_offs_waits_for_them_off_lockstep_only():
    # no bus: the hand-off count is the composite's own (the session is never opened)
    done: list[str] = []
    locked = Composite("robot", set(), robot="khepera", time_mode=TimeMode.LOCKSTEP)
    locked.after_hand_offs(lambda: done.append("lockstep"))
    assert done == ["lockstep"]  # in lockstep at once, as every put
    composite = Composite("robot", set(), robot="khepera", time_mode=TimeMode.WALL)
    assert composite.later is not None
    composite.after_hand_offs(lambda: done.append("nothing waits"))
    composite.later.handed = 1  # a hand-off waits in the inbox
    composite.after_hand_offs(lambda: done.append("fields"))

    def broken() -> None:
        raise RuntimeError("boom")

    composite.after_hand_offs(broken)
    assert done == ["lockstep", "nothing waits"]
    composite.later.dispatched()
    composite.later.flush()
    assert done == ["lockstep", "nothing waits", "fields"]
    assert composite.drops.handler_errors == 1  # the broken one counted, the loop went on
