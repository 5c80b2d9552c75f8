"""Replay-based regression tests: the cores reproduce the golden recording of task 1A exactly.

A behavior change fails here with the first differing message. If the change is wanted, re-bless:
``python -m tests.replay.golden``.
"""

from __future__ import annotations

import re
from pathlib import Path

import msgspec
import pytest

from nad.services.organization.core import DEFAULT_NETWORK
from nad.tools.evaluation.core_replay import (
    first_difference,
    load_streams,
    replay_motion,
    replay_organization,
    replay_vision,
)

GOLDEN = Path(__file__).parents[1] / "data" / "task1a.mcap"


@pytest.fixture(scope="module")
def streams():
    return load_streams(GOLDEN)


def test_golden_file_is_small_and_complete(streams):
    assert GOLDEN.stat().st_size < 2_000_000
    n = len(streams["clock"])
    assert n > 100
    for suffix in ("org/state", "org/behaviors", "vision/detections", "cmd/wheels", "motion/state"):
        # every tick answered, except possibly the last one the run was stopped in
        assert n - 1 <= len(streams[suffix]) <= n, suffix
    assert any(g.state == "reached" for g in streams["org/goal/status"].values())


@pytest.mark.parametrize(
    "replay",
    [replay_organization, replay_vision, replay_motion],
    ids=["organization", "vision", "motion"],
)
def test_core_reproduces_the_recording_exactly(streams, replay):
    assert first_difference(replay(streams)) is None


def test_a_changed_coupling_weight_fails_with_a_readable_diff(streams, tmp_path):
    text = Path(DEFAULT_NETWORK).read_text()
    # The default neuron's excitation of determineGreenTarget (and = { default = 0.25 } or similar):
    changed, n = re.subn(
        r"(label = \"determineGreenTarget\"[^\[]*?and = \{ default = )0\.25",
        r"\g<1>0.3",
        text,
        count=1,
    )
    assert n == 1, "the network file no longer has the weight this test changes"
    net = tmp_path / "khepera_changed.toml"
    net.write_text(changed)
    report = first_difference(replay_organization(streams, net))
    assert report is not None
    assert (
        report.startswith("first difference on org/")
        and "recorded" in report
        and "replayed" in report
    )
    assert "at t = " in report


def test_a_changed_motion_is_caught(streams, monkeypatch):
    from nad.services.motion import core as motion_core

    original = motion_core.MotionCore.__init__

    def slower(self, config=None):
        original(self, config)
        self.config = msgspec.structs.replace(
            self.config, ground_margin=self.config.ground_margin + 0.01
        )

    monkeypatch.setattr(motion_core.MotionCore, "__init__", slower)
    report = first_difference(replay_motion(streams))
    # The ground aim moves; the target approach lines up with it, so the wheels differ first.
    assert report is not None and ("ground_distance" in report or "cmd/wheels" in report)
