"""Selection fields: one peak among equal bricks, hysteresis, memory time, determinism, config."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from nad.services.vision import VisionConfig, VisionConfigError, VisionCore, default_camera_model
from nad.services.vision.selection import (
    REFERENCE_WIDTH,
    SelectionConfig,
    SelectionField,
    hold_time,
    memory_tau,
    switch_difference,
)
from tests.helpers.messages import seen_target
from tests.vision.synthetic_camera import RED, Box, render

CAMERA = default_camera_model()
DT_NS = 45_000_000  # one simulator tick
C = SelectionConfig()


def _bump(size: int, centre: int, pixels: float, width: int = REFERENCE_WIDTH) -> np.ndarray:
    counts = np.zeros(size)
    counts[centre - width // 2 : centre - width // 2 + width] = pixels
    return counts


def _peaks(u: np.ndarray) -> int:
    above = np.concatenate(([0], (u > 0).astype(np.int8), [0]))
    return int(np.count_nonzero(np.diff(above) == 1))


def _run(field: SelectionField, counts: np.ndarray, seconds: float, dt: float = 0.045) -> None:
    for _ in range(round(seconds / dt)):
        field.step(counts, dt)


def test_two_equal_inputs_give_one_peak():
    for pixels, width in ((8.0, 3), (12.0, 6), (40.0, 6), (40.0, 12)):
        f = SelectionField(C, 60, memory_tau(C))
        both = _bump(60, 15, pixels, width) + _bump(60, 45, pixels, width)  # exactly equal
        _run(f, both, 2.0)
        assert _peaks(f.u) == 1, (pixels, width)
        assert f.peak() is not None and abs(f.peak() - 15) <= width or abs(f.peak() - 45) <= width


def test_no_input_no_peak():
    f = SelectionField(C, 60, memory_tau(C))
    _run(f, np.zeros(60), 5.0)
    assert f.peak() is None and f.at_rest


def _chosen_then_rival(rival: float, seconds: float = 3.0) -> int | None:
    """A chosen (left) and an equal rival (right) brick, the chosen's peak formed first; then the
    rival's input rises to ``rival`` (units of input_gain above the chosen's)."""
    a = C.saturation_px / 2
    f = SelectionField(C, 60, memory_tau(C))
    _run(f, _bump(60, 15, a) + _bump(60, 45, a * 0.999), 2.0)
    assert f.peak() is not None and f.peak() < 30
    _run(f, _bump(60, 15, a) + _bump(60, 45, a + rival * C.saturation_px / C.input_gain), seconds)
    return f.peak()


def test_switches_only_past_the_set_input_difference():
    d = switch_difference(C)
    assert 0.5 <= d <= 1.5  # the README's figure: a rival needs ~1.0 more input (50 % more pixels)
    for below in (0.0, 0.5 * d, 0.85 * d):
        peak = _chosen_then_rival(below)
        assert peak is not None and peak < 30, below  # stays on the chosen brick
    peak = _chosen_then_rival(1.15 * d)
    assert peak is not None and peak > 30  # the clearly stronger rival takes over


@pytest.mark.parametrize("dt", [0.02, 0.045, 0.1])
def test_memory_time_is_the_parameter_within_10_percent_at_any_rate(dt):
    for hold in (C.hold_s, 2.0):
        c = replace(C, hold_s=hold)
        assert abs(hold_time(c, memory_tau(c), dt) - hold) <= 0.1 * hold


def _frames(boxes: list[Box]) -> np.ndarray:
    return render(CAMERA, boxes)


def _track(core: VisionCore, frames: list[np.ndarray], t0: int = 0) -> list:
    out = []
    for i, frame in enumerate(frames):
        dets = {d.color: d for d in core.process(frame, CAMERA, "red", None, t0 + i * DT_NS)}
        out.append(dets["red"])
    return out


def test_a_hidden_brick_is_held_for_hold_s_then_dropped_and_flagged():
    seen = [_frames([Box(0.2, 0.02, 0.025, RED)])] * 40  # 1.8 s
    hidden = [_frames([])] * 100  # 4.5 s: nothing red, the brick vanished inside the view
    dets = _track(VisionCore(), seen + hidden)
    assert all(d.visible and not d.held for d in dets[:40])
    held = [d for d in dets[40:] if d.visible]
    assert all(d.held and not d.at_bottom for d in held)
    assert held == dets[40 : 40 + len(held)]  # held from the first hidden frame, then gone
    assert held[0].angle == dets[39].angle and held[0].distance == dets[39].distance
    assert abs(len(held) * DT_NS / 1e9 - C.hold_s) <= 0.1 * C.hold_s


def test_a_brick_that_leaves_through_the_image_edge_is_dropped_at_once():
    edge = Box(0.2, 0.115, 0.025, RED)  # at the left edge of the view
    dets = _track(VisionCore(), [_frames([edge])] * 30 + [_frames([])] * 5)
    assert dets[29].visible and not dets[29].held
    assert not any(d.visible for d in dets[30:])


def test_reports_the_brick_under_the_peak_and_keeps_it_while_a_similar_one_comes_in():
    left, right = Box(0.2, 0.04, 0.025, RED), Box(0.19, -0.04, 0.025, RED)  # right: larger
    core = VisionCore()
    first = _track(core, [_frames([left])] * 30)[-1]
    both = _track(core, [_frames([left, right])] * 40, 30 * DT_NS)
    assert first.angle > 0 and all(
        d.angle == first.angle and d.distance == first.distance for d in both
    )
    # the largest region, what vision reported before the fields, is the right one
    plain = VisionCore(replace(VisionConfig.default(), selection=replace(C, enabled=False)))
    assert _track(plain, [_frames([left, right])])[0].angle < 0


def test_a_peak_needs_input_and_never_invents_a_brick():
    core = VisionCore()
    dets = _track(core, [_frames([])] * 50)
    assert not any(d.visible for d in dets)
    assert all(u.max() <= 0 for _, u, _, _, _ in core.selection.snapshot())


def test_deterministic_same_frames_same_output_and_fields():
    frames = [_frames([Box(0.2, 0.03, 0.025, RED), Box(0.25, -0.04, 0.025, RED)])] * 20 + [
        _frames([Box(0.25, -0.04, 0.025, RED)])
    ] * 20
    a, b = VisionCore(), VisionCore()
    assert _track(a, frames) == _track(b, frames)
    for (na, ua, sa, pa, ha), (nb, ub, sb, pb, hb) in zip(
        a.selection.snapshot(), b.selection.snapshot(), strict=True
    ):
        assert na == nb and pa == pb and ha == hb
        assert np.array_equal(ua, ub) and np.array_equal(sa, sb)


def test_one_brick_reports_exactly_what_the_largest_region_gives():
    frames = [_frames([Box(0.15 + 0.005 * i, 0.03 - 0.002 * i, 0.025, RED)]) for i in range(20)]
    plain = VisionCore(replace(VisionConfig.default(), selection=replace(C, enabled=False)))
    assert _track(VisionCore(), frames) == _track(plain, frames)


@pytest.mark.parametrize(
    "change, named",
    [
        ({"inhibition": 0.0}, "selection.inhibition"),
        ({"memory_gain": 0.1}, "selection.memory_gain"),
        ({"input_gain": 0.2}, "selection.input_gain"),
        ({"tau_s": -1.0}, "selection.tau_s"),
        ({"hold": 3.0}, "selection.hold"),
    ],
)
def test_a_bad_field_config_is_refused_naming_the_field(change, named):
    with pytest.raises(VisionConfigError, match=named.replace(".", r"\.")):
        VisionConfig.from_dict({"selection": change}, "my.toml")


def test_the_memory_tau_grows_with_the_hold_time():
    assert memory_tau(replace(C, hold_s=1.0)) < memory_tau(C) < memory_tau(replace(C, hold_s=6.0))
    assert math.isfinite(memory_tau(C))


def test_motion_takes_no_fix_from_a_held_detection():
    from nad.bus_schemas import UNSTAMPED, Detections
    from nad.services.motion.core import MotionCore
    from tests.motion.kinematic_world import behaviors

    def seen(angle: float, held: bool) -> Detections:
        det = seen_target("green", angle=angle, distance=0.3, area=0.01, bottom_row=80, held=held)
        return Detections(header=UNSTAMPED, image_stamp=0, detections=[det], target_color="green")

    motion = MotionCore()
    pursue = behaviors("pursueTarget", target="green", ground="lightblue")
    motion.step(dt=0.045, behaviors=pursue, detections=seen(0.2, held=False))
    aim, fixed = motion.tracks["target"].aim, motion.tracks["target"].last_fix
    motion.step(dt=0.045, detections=seen(-0.4, held=True))  # a stale bearing: not taken
    assert motion.tracks["target"].aim == aim and motion.tracks["target"].last_fix == fixed
    motion.step(dt=0.045, detections=seen(-0.4, held=False))  # a real sighting is
    assert motion.tracks["target"].aim != aim
    assert seen(-0.4, held=True).current().detections[0].visible is False
    plain = seen(0.1, held=False)
    assert plain.current() is plain  # nothing held: the message itself, no copy
