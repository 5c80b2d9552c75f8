"""A worker that dies under a run: the batch goes on, the run that kills its worker is given up,
every other run's result comes (tools/evaluation/pool.py)."""

from __future__ import annotations

import pytest

from nad.tools.evaluation import batch
from tests.helpers.dying_runs import run_or_die


def _jobs(folder, names):
    return [batch.Job(str(folder / n), "deliver", {}, None, 180.0) for n in names]


@pytest.mark.timeout(120)
def test_a_run_that_kills_its_worker_is_given_up_and_every_other_run_ends(tmp_path):
    names = ["a", "b", "dies", "c", "d", "e", "f"]
    results = batch.run_jobs(_jobs(tmp_path, names), workers=2, run=run_or_die)
    assert [r.scenario for r in results] == [str(tmp_path / n) for n in names]  # all, in order
    outcomes = {n: r.outcome for n, r in zip(names, results, strict=True)}
    assert outcomes.pop("dies") == "error" and set(outcomes.values()) == {"success"}
    assert "worker process died under it 2 times" in results[2].reason


@pytest.mark.timeout(120)
def test_a_run_whose_worker_died_once_is_run_again(tmp_path):
    names = ["a", "dies-once", "b", "c"]
    results = batch.run_jobs(_jobs(tmp_path, names), workers=2, run=run_or_die)
    assert [r.outcome for r in results] == ["success"] * 4
    assert (tmp_path / "dies-once.died").exists()  # it did die, the first time
