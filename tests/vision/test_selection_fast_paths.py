"""The selection's fast paths give what the general computation gives: one region under the
peak without the output's weights, a cleared input without a write, the camera's nodes kept."""

from __future__ import annotations

import numpy as np

from nad.services.vision import default_camera_model
from nad.services.vision.selection import (
    Selection,
    SelectionConfig,
    SelectionField,
    _under_peak,
    memory_tau,
)

C = SelectionConfig()
SIZE = 60


def _scored(field: SelectionField, profiles: list[np.ndarray]) -> int:
    """The general rule: the output above 0 as weights, the first highest score if above 0."""
    weight = np.where(field.u > 0, field.output(), 0.0)
    scores = [float(weight @ p) for p in profiles]
    best = max(range(len(scores)), key=scores.__getitem__) if scores else -1
    return best if best >= 0 and scores[best] > 0 else -1


def test_one_region_under_the_peak_as_the_scores_say() -> None:
    rng = np.random.default_rng(751)
    field = SelectionField(C, SIZE, memory_tau(C))
    checked = {0: 0, -1: 0}
    for trial in range(600):
        counts = np.zeros(SIZE)
        lo = int(rng.integers(0, SIZE - 2))
        counts[lo : lo + int(rng.integers(1, 12))] = rng.integers(1, 30)
        field.step(counts, 0.045)
        if trial % 7 == 0:  # a rival far away now and then: the peak may be elsewhere
            field.step(np.roll(counts, SIZE // 2) * 2, 0.045)
        # the profile of one region: its own pixels, here or elsewhere
        profile = np.zeros(SIZE)
        at = int(rng.integers(0, SIZE - 2))
        profile[at : at + int(rng.integers(1, 8))] = rng.integers(1, 40)
        for p in ([profile], [counts], [profile, counts], [counts, profile], []):
            expected = _scored(field, p)
            assert _under_peak(field, p) == expected
            if len(p) == 1:
                checked[expected] += 1
    assert checked[0] > 50 and checked[-1] > 50  # both answers were compared


def test_cleared_input_is_zero_after_a_step() -> None:
    field = SelectionField(C, SIZE, memory_tau(C))
    field.clear_input()
    assert not field.input.any()
    counts = np.zeros(SIZE)
    counts[10:16] = 20
    field.step(counts, 0.045)
    assert field.input.any()
    field.reset()
    field.clear_input()
    assert not field.input.any()


def test_columns_follow_a_new_camera_model() -> None:
    selection = Selection(C)
    wide, narrow = default_camera_model(160, 120), default_camera_model(80, 60)
    first = selection._columns(wide, 160).copy()
    assert selection._columns(wide, 160) is selection._columns(wide, 160)
    other = selection._columns(narrow, 80)
    assert other.shape == (80,)
    assert np.array_equal(selection._columns(wide, 160), first)
