"""Re-bless the golden recording the replay tests run against (on purpose, after a wanted change).

    python -m tests.replay.golden            # runs task 1A in lockstep, writes tests/data/task1a.mcap
    python -m tests.replay.golden --check    # only replays the cores against the current golden file

Run from the repository's root: a developer's script, kept out of the installed package (it
writes into the checkout's tests/).

The replay tests (tests/replay/) feed the recorded inputs to the organization, vision and motion
cores and require the recorded outputs exactly, so any change of behavior fails them with the first
differing message. When the change is intended, re-bless, look at the new sequence, commit.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from tests.helpers.runs import TASK_1A

REPO = Path(__file__).resolve().parents[2]
GOLDEN = REPO / "tests" / "data" / "task1a.mcap"
RUN = [*TASK_1A, "--no-plots", "--timeout", "120"]
MAX_BYTES = 2_000_000


def bless() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run(
            [sys.executable, "-m", "nad.tools.nad", "run", *RUN, "--out", tmp], cwd=REPO
        )
        if r.returncode != 0:
            print("the run did not reach its goal; golden file left as it was", file=sys.stderr)
            return 1
        size = (Path(tmp) / "run.mcap").stat().st_size
        if size > MAX_BYTES:
            print(
                f"recording is {size} bytes, over the {MAX_BYTES} limit; not blessed",
                file=sys.stderr,
            )
            return 1
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(Path(tmp) / "run.mcap", GOLDEN)
    print(f"blessed {GOLDEN.relative_to(REPO)} ({size} bytes)")
    return check()


def check() -> int:
    from nad.tools.evaluation.core_replay import (
        first_difference,
        load_streams,
        replay_motion,
        replay_organization,
        replay_vision,
    )

    streams = load_streams(GOLDEN)
    bad = 0
    for name, replay in (
        ("organization", replay_organization),
        ("vision", replay_vision),
        ("motion", replay_motion),
    ):
        diff = first_difference(replay(streams))
        print(f"{name}: {'reproduced exactly' if diff is None else diff}")
        bad += diff is not None
    return 1 if bad else 0


def main() -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tests.replay.golden",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--check", action="store_true", help="only compare the cores with the golden file"
    )
    args = parser.parse_args()
    return check() if args.check else bless()


if __name__ == "__main__":
    sys.exit(main())
