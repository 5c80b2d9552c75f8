"""In-process, a message only observers read is built while someone reads it: a subscriber
gets every tick's, and the services' own inputs are always published."""

from __future__ import annotations

from nad.tools.evaluation.inprocess import InProcessSystem


def test_org_state_and_vision_fields_are_published_only_while_read():
    system = InProcessSystem("task1a", "deliver", {"object": "green", "ground": "lightblue"})
    for _ in range(3):
        system.step()
    by_stamp = system.bus.by_stamp
    assert not by_stamp["org/state"] and not by_stamp["vision/fields"]
    assert by_stamp["org/behaviors"] and by_stamp["vision/detections"]  # tick inputs
    got: dict[str, list[int]] = {"org/state": [], "vision/fields": []}
    for suffix, stamps in got.items():
        system.subscribe(suffix, lambda m, _k, s=stamps: s.append(m.header.stamp))
    for _ in range(4):
        system.step()
    for suffix, stamps in got.items():
        assert len(stamps) == 4, suffix
        assert stamps == sorted(set(stamps)), suffix
