"""Under a realism profile the whole system in lockstep, separate processes and all, is still
deterministic: two ``nad run --realism webcam`` runs give identical recordings, camera frames
included; and a bad profile is refused before anything starts, naming the field."""

from __future__ import annotations

import json
import subprocess

import pytest

from nad.services.recorder.reader import open_recording
from tests.helpers.procs import nad
from tests.helpers.runs import WEBCAM_2A

COMPARED_RUNS = (
    True  # two webcam runs compared: after every other module, alone (tests/conftest.py)
)
KEPT = ("sim/truth", "org/behaviors", "cmd/wheels", "vision/detections", "sensors/proximity")


def _nad_run(out, *extra: str) -> subprocess.CompletedProcess:
    return nad(
        "run",
        "--scenario",
        "task2a",
        "--no-plots",
        "--timeout",
        "30",
        "--out",
        str(out),
        *extra,
        timeout=200,
    )


@pytest.mark.timeout(300)
def test_two_lockstep_runs_under_the_webcam_profile_are_identical(lockstep_run):
    """The session's webcam run (tests/evaluation/test_inprocess_equivalence.py reads it too)
    and a second one made here, each alone (tests/helpers/runs.py)."""
    runs, frames = [], []
    for run in (lockstep_run(*WEBCAM_2A), lockstep_run.alone(*WEBCAM_2A)):
        r = run.proc
        assert r.returncode in (0, 1), r.stdout[-2000:] + r.stderr[-2000:]
        msgs = list(open_recording(run.out / "run.mcap"))
        runs.append(
            sorted(
                (
                    json.loads(m.payload)["header"]["stamp"],
                    m.key,
                    json.dumps({k: v for k, v in json.loads(m.payload).items() if k != "header"}),
                )
                for m in msgs
                if m.key.endswith(KEPT)
            )
        )
        frames.append([(m.log_time, m.payload) for m in msgs if m.key.endswith("camera/image")])
    # every tick before the last one both recorded (the tick in flight when nad run stops the
    # clock may or may not reach the recording)
    last = min(run[-1][0] for run in runs)
    runs = [[r for r in run if r[0] < last] for run in runs]
    frames = [[p for t, p in run if t < last] for run in frames]
    assert len(runs[0]) > 1000 and runs[0] == runs[1]
    assert len(frames[0]) > 100 and frames[0] == frames[1]


def test_a_bad_profile_is_refused_before_the_run(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\nnoise_sigma = -2\n")
    r = _nad_run(tmp_path / "o", "--realism", str(bad))
    assert r.returncode == 2 and "realism.camera.noise_sigma: must be >= 0" in r.stderr
    assert not (tmp_path / "o" / "run.mcap").exists()
