"""The scene memory in the whole system (in-process lockstep wiring of the real nodes): a far
target in a large arena, out of the camera's reach from the start, is found by a search that
goes where it has not looked. Judged by the ground truth."""

from __future__ import annotations

from pathlib import Path

from nad.tools.evaluation.runner import run_one

SCENARIO = (
    Path(__file__).resolve().parents[1] / "data" / "scenarios" / "far_target_large_arena.toml"
)
PATIENCE_S = 1100 * 0.045  # the Khepera network's patience for a motor neuron, 49.5 s


def queue_ahead(runs, items) -> None:
    """The run computed ahead in a process of its own (tests/conftest.py, tests/helpers/runs.py)."""
    if items:
        runs.call(
            ("run_one", "far_target_large_arena", "deliver"), run_one, str(SCENARIO), "deliver"
        )


def test_a_far_target_in_a_large_arena_is_found_and_delivered(lockstep_run):
    queue_ahead(lockstep_run, [True])
    result = lockstep_run.result(("run_one", "far_target_large_arena", "deliver"))
    assert result.outcome == "success", result.reason
    # Found within one patience period of the search (before the memory: none in two).
    assert result.time_to_goal is not None and result.time_to_goal < 2 * PATIENCE_S
