"""Labelled camera frames of a generated arena, rendered once a session for every test that reads
the same ones (tests/vision/test_calibrate.py and test_in_turn.py score on arena 3's frames
under the harsh profile): rendering and labelling 240 frames takes about a second."""

from __future__ import annotations

import functools
import random

from nad.tools.evaluation.frames import LabelledFrame, arena_world, scene_frames


@functools.cache
def arena_frames(seed: int, profile: str | None, count: int) -> tuple[LabelledFrame, ...]:
    """``scene_frames`` of arena ``seed`` (its first) under ``profile``, poses drawn from
    ``random.Random(1)``; the frames are read, never changed, by the tests that share them."""
    return tuple(scene_frames(arena_world(seed, 0, realism=profile), count, random.Random(1)))
